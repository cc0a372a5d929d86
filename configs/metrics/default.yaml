n_samples: 20000
dice_spacing_mm: 1.0
roughness_end_margin_mm: 2.0   # Laplacian roughness of the wall: vertices within 2 mm of the sweep's two ends (caps) left out
