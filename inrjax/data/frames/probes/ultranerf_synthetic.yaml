# The Ultra-NeRF synthetic sweeps (Wysocki et al., MIDL 2023; github.com/magdalena-wysocki/ultra-nerf),
# e.g. ../shared/data/ultranerf_synthetic_l2: 256 x 512 (W x H) 8-bit frames and poses.npy [N, 4, 4].
# Where each number comes from (the repository, read 2026-12-24):
# - width 80 mm, depth 140 mm: README ("Synthetic data: 0.31 x 0.27 mm, depth 140 mm, width 80 mm") and
#   logs/synthetic_200k/config.txt (probe_depth = 140, probe_width = 80); spacing sx = 80 / 256 and
#   sy = 140 / 512, as the code computes (run_ultra_nerf.py: sy = probe_depth / H, sx = probe_width / W).
#   Its renderer samples depth with linspace(0, 140, 512), a 140 / 511 step: 0.27 mm apart at the bottom row.
# - mm, probe to world: load_us.py scales poses[:, :3, 3] by 0.001 to metres, so the file holds mm.
# - axes and origin: run_nerf_helpers.py get_rays_us_linear puts ray i at t + R @ [(i - W / 2) * sw, 0, 0],
#   going along R @ [0, 1, 0]: pose x along the columns, pose y down the rows, the origin at column W / 2 = 128
#   of the top row; z (never used there) is the elevation, along which this sweep moves (0.27 mm a frame).
# - the rotations of l2 are off SO(3) by up to 0.010 (|R^T R - I|, frame 199, about 0.6 deg of skew), hence
#   the tolerance; they are projected onto the nearest rotation.
# - no timestamps: frame_rate_hz is an assumption (only the breathing filters read it).
probe:
  kind: linear
  width_mm: 80.0
  depth_mm: 140.0
poses:
  maps: probe_to_world
  units: mm
  layout: row_major
  lateral_axis: x
  depth_axis: y
  origin_px: [128, 0]
  orthonormal_tol: 0.02
frame_rate_hz: 10.0
