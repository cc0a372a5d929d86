# A small network for CPU runs: L=6, SIREN 3 x 128. L=6 is the lowest mean INR ASSD over the
# tuning volunteers r1-r3 (experiment=select_encoding; L=0 and L=4 collapse on some of them).
num_freqs: 6
include_input: true
depth: 3
width: 128
omega0: 30.0
hidden_omega0: 30.0
dtype: float32  # bfloat16: hidden matmuls and activations in bf16 (GPU: 2.4x tf32, accuracy within 1 %; docs/bench-history.md)
