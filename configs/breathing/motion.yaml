# Every valid frame trains; each is mapped to the exhale reference by p - s_i w - delta_i, with
# s_i the probe's AP height above the envelope of its exhale minima, w [3] learned per sweep and
# delta_i per-frame residual translations kept small and smooth (inrjax/inr/motion.py); w starts
# at the anatomy's shift (along the sweep axis and along AP) with which the exhale frames best
# predict the inhale ones at the same rest position, where that is informative
# (inrjax/breathing/along_vessel.py), else at 0.
mode: motion
stride: 1
motion_residual: true
motion_lr_scale: 10.0   # correction lr = 10 x the field's
motion_l2: 1.0e-3       # mean |delta_i|^2 weight, per mm^2
motion_smooth: 1.0e-1   # mean |second difference of delta|^2 weight, per mm^2
motion_along_vessel: true   # start w from the images' estimate (along the vessel and AP)
