# @package _global_
# The motion model with a non-rigid displacement (issue 35): every valid frame trains, each mapped
# to the exhale reference by p - (s_i (w + A(x)) + r_i B(x) + delta_i), with A and B smooth fields
# over the sweep's box (cubic B-splines on 5^3 control points, bounded, membrane-regularised;
# inrjax/inr/deformation.py), s_i the breathing state and r_i its rate (hysteresis). The fit knows
# the form only, nothing of the simulator's breathing model.
defaults:
  - motion
  - _self_
motion:
  nonrigid: true
