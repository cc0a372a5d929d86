# @package _global_
# The free-breathing sweeps of Table I reconstructed from every frame, with no breathing filter:
# the distortion the exhale filter removes (compare with table1's free-breathing rows).
#
#   python -m inrjax -m experiment=no_compensation
#   python -m experiments.tables no_compensation multirun/no_compensation/<date>/<time> \
#       --table1 multirun/table1/<date>/<time> --readme experiments/README.md
#
# Three fit seeds per job (seeds: 3, vmapped), as table1: tables give seed mean +- sd.
# Runtime and expected values: experiments/README.md (the block names its commit).
defaults:
  - override /breathing: none
experiment: no_compensation
seeds: 3
hydra:
  sweeper:
    params:
      volunteer: v1,v2
