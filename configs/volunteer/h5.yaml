# Held-out random volunteer h5 of experiment correct_world (issue 35): volunteer=random drawn with
# seed 105; never used to choose a setting.
defaults:
  - random
name: h5
seed: 105
