# Largest connected component per slice; a slice whose aorta radius departs more than 25 %
# from its reference keeps only its intensity loss. Reference: the median radius of the 5
# judged slices before and after (`centred`), or the paper's moving average of the previous
# 5 good slices (`causal`, which cascades once an aneurysm widens: see breathing/qc.py).
enabled: true
max_rel_change: 0.25
window: 5
reference: centred
max_shift_rel: 0.5   # centred only: also flag an aorta centroid > 0.5 radii from its neighbours'
