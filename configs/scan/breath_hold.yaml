# @package _global_
# Breath-hold (paper): the volunteer exhales and holds the button; the robot moves and frames
# are kept only while it is held, then two free breaths. Every third kept frame trains the INR
# (breathing=button). The robot is moving about half the time, so the scan runs twice as long
# to cover the same stretch of aorta as a free-breathing one.
defaults:
  - override /breathing: button
volunteer:
  breathing:
    mode: breath_hold
sim:
  n_frames: 800
