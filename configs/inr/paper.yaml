# The paper's network: positional encoding L=10 + SIREN 6 x 256, two heads: the defaults of
# inrjax.inr.siren.ModelConfig. inr.dtype=bfloat16: hidden matmuls and activations in bf16
# (GPU: 2.4x tf32, accuracy within 1 %; docs/bench-history.md).
{}
