# Held-out random volunteer h1 of experiment correct_world (issue 35): volunteer=random drawn with
# seed 101; never used to choose a setting.
defaults:
  - random
name: h1
seed: 101
