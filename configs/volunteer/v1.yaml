# Volunteer v1: slim, 50 mm infrarenal AAA, calm breathing (4 s, 8 mm skin AP).
# Plain keys; sim.anatomy.presets.load_preset reads them (a scalar = a fixed value, [lo, hi] = a range).
name: v1
seed: 1
anatomy:
  aorta_length_mm: 150.0
  aorta_radius_mm: 10.0
  aorta_taper: 0.85
  aorta_x_mm: 8.0
  sway_mm: 3.0
  wall_mm: 2.0
  aneurysm_prob: 1.0
  aneurysm_max_diameter_mm: 50.0
  aneurysm_length_mm: 70.0
  aneurysm_centre_frac: 0.35
  spine_depth_mm: 82.0
  fat_mm: 14.0
  muscle_mm: 10.0
  gas_prob: 0.5
breathing:
  period_s: 4.0
  amplitude_mm: 8.0
  n_exp: 2.0
  ap_fraction: 0.6
  cc_per_ap: 0.8
