# The Ultra-NeRF synthetic sweep l2 (../shared/data, MIT): 200 linear-probe frames of a simulated liver,
# no masks (intensity only), with the shipped probe file (its header says where each number comes from).
kind: frames
path: ../shared/data/ultranerf_synthetic_l2
probe: ultranerf_synthetic
