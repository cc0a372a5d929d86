# @package _global_
# The non-rigid model's upper bound (simulated sweeps only): every frame's points mapped to the
# exhale anatomy by the simulator's true breathing (sim/world/tissue.breathing_rest_map), at the
# frame's time; nothing about the motion is learned.
defaults:
  - motion
  - _self_
motion:
  field_from_truth: true
