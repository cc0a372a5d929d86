# Largest connected component per slice; a slice whose aorta radius departs more than 25 %
# from the moving average of the previous 5 good slices keeps only its intensity loss.
enabled: true
max_rel_change: 0.25
window: 5
