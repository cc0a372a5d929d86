# Held-out random volunteer h4 of experiment correct_world (issue 35): volunteer=random drawn with
# seed 104; never used to choose a setting.
defaults:
  - random
name: h4
seed: 104
