# @package _global_
# Every valid frame trains; each is mapped to the exhale reference by p - s_i w - delta_i, with
# s_i the probe's AP height above the envelope of its exhale minima, w [3] learned per sweep and
# delta_i per-frame residual translations kept small and smooth (inrjax/inr/motion.py, whose
# MotionConfig is the `motion` node: motion.lr_scale=10 x the field's lr, motion.l2=1e-3 and
# motion.smooth=0.1 per mm^2 by default); w starts at the anatomy's shift (along the sweep axis
# and along AP) with which the exhale frames best predict the inhale ones at the same rest
# position, where that is informative (inrjax/breathing/along_vessel.py), else at 0.
breathing:
  mode: motion
motion:
  along_vessel: true
