# A small network for CPU runs: L=6, SIREN 3 x 128.
num_freqs: 6
include_input: true
depth: 3
width: 128
omega0: 30.0
hidden_omega0: 30.0
