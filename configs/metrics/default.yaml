n_samples: 20000
dice_spacing_mm: 1.0
