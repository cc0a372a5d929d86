# Volunteer v2: heavier (22 mm fat), shallower spine, 40 mm AAA; faster, deeper, more
# irregular breathing (3.5 s, 11 mm skin AP).
name: v2
seed: 2
anatomy:
  aorta_length_mm: 140.0
  aorta_radius_mm: 9.0
  aorta_taper: 0.8
  aorta_x_mm: 5.0
  sway_mm: 5.0
  wall_mm: 1.8
  aneurysm_prob: 1.0
  aneurysm_max_diameter_mm: 40.0
  aneurysm_length_mm: 55.0
  aneurysm_centre_frac: 0.3
  spine_depth_mm: 76.0
  fat_mm: 22.0
  muscle_mm: 8.0
  gas_prob: 0.7
  belly_curv_x: 0.0018
  lordosis_mm: 6.0
breathing:
  period_s: 3.5
  amplitude_mm: 11.0
  n_exp: 1.5
  ap_fraction: 0.45
  cc_per_ap: 0.6
  period_cv: 0.15
  amplitude_cv: 0.2
