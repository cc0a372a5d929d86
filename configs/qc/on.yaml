# Largest connected component per slice; a slice whose aorta radius departs more than 25 %
# from its reference keeps only its intensity loss. Reference: the median radius of the 5
# judged slices before and after (`centred`), or the paper's moving average of the previous
# 5 good slices (`causal`, which cascades once an aneurysm widens: see breathing/qc.py); centred
# also flags an aorta centroid > 0.5 radii from its neighbours'. inrjax.breathing.selection.QcConfig's defaults.
enabled: true
