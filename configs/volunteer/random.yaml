# A volunteer drawn from the default ranges of sim.anatomy.phantom_sample.VolunteerConfig and
# sim.breathing.BreathingConfig; pick another with volunteer.seed=N. Add keys under
# anatomy / breathing to narrow a range ([lo, hi]) or fix a value.
name: random
seed: 0
anatomy: {}
breathing: {}
