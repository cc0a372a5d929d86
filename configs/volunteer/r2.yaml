# Random volunteer r2 of experiment motion_vs_gating: volunteer=random drawn with seed 2.
defaults:
  - random
name: r2
seed: 2
