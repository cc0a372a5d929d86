# @package _global_
# The free-breathing sweeps of Table I reconstructed from every frame, with no breathing filter:
# the distortion the exhale filter removes (compare with table1's free-breathing rows).
#
#   python -m inrjax -m experiment=no_compensation
#   python -m experiments.tables no_compensation multirun/no_compensation/<date>/<time> \
#       --table1 multirun/table1/<date>/<time> --readme experiments/README.md
#
# Runtime: 1.5 min of job time for both jobs on 2 shared CPU cores with table1's cached sweeps.
# Expected (2026-12-14, commit 2a283fd6): INR ASSD with every frame 0.90 (V1) / 0.93 mm (V2),
#   against 0.61 / 1.03 mm exhale-gated (table1); volume change -12 % / -5 %.
defaults:
  - override /breathing: none
experiment: no_compensation
hydra:
  sweeper:
    params:
      volunteer: v1,v2
