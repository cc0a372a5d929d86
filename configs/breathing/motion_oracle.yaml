# @package _global_
# The motion model with w fixed at the simulator's true breathing motion (simulated sweeps only):
# every frame mapped to the exhale reference by p - s_i w_true, nothing about the motion learned.
# The upper bound of breathing=motion, whose learned w misses the craniocaudal part.
defaults:
  - motion
  - _self_
motion:
  w_from_truth: true
