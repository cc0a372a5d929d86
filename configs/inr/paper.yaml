# The paper's network: positional encoding L=10 + SIREN 6 x 256, two heads.
num_freqs: 10
include_input: true
depth: 6
width: 256
omega0: 30.0
hidden_omega0: 30.0
dtype: float32  # bfloat16: hidden matmuls and activations in bf16 (GPU: 2.4x tf32, accuracy within 1 %; docs/bench-history.md)
