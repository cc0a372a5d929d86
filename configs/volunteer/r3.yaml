# Random volunteer r3 of experiment motion_vs_gating: volunteer=random drawn with seed 3.
defaults:
  - random
name: r3
seed: 3
