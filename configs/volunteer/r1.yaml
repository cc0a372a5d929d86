# Random volunteer r1 of experiment motion_vs_gating: volunteer=random drawn with seed 1.
defaults:
  - random
name: r1
seed: 1
