# @package _global_
# Breath-hold (paper): the volunteer exhales and holds the button; the robot moves and frames
# are kept only while it is held, then two free breaths. Every third kept frame trains the INR
# (breathing=button). The robot is moving about 40 % of the time, so the scan runs 2.5 times as
# long (140 s) to cover the same stretch of aorta as a free-breathing one at the same step
# (kept frames 0.15 mm apart, training frames 0.45 mm: a faster step leaves the compounding
# baseline gaps where a training frame's mask came out empty).
defaults:
  - override /breathing: button
volunteer:
  breathing:
    mode: breath_hold
sim:
  n_frames: 1400
