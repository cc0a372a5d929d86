# A small network for CPU runs: L=6, SIREN 3 x 128. L=6 is the lowest mean INR ASSD over the
# tuning volunteers r1-r3 (experiment=select_encoding; L=0 and L=4 collapse on some of them).
num_freqs: 6
depth: 3
width: 128
