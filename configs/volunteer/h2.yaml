# Held-out random volunteer h2 of experiment correct_world (issue 35): volunteer=random drawn with
# seed 102; never used to choose a setting.
defaults:
  - random
name: h2
seed: 102
