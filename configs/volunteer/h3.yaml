# Held-out random volunteer h3 of experiment correct_world (issue 35): volunteer=random drawn with
# seed 103; never used to choose a setting.
defaults:
  - random
name: h3
seed: 103
