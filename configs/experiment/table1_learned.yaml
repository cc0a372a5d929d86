# @package _global_
# Table I with the learned segmenter (issue 11): the robot servos on the U-Net's masks and the
# INR and compounding train on them (sim.segmenter.kind=learned, the shipped checkpoint).
#
#   python -m inrjax -m experiment=table1_learned
#   python -m experiments.tables table1 multirun/table1_learned/<date>/<time> --name table1_learned --readme experiments/README.md
#
# Runtime: see experiments/README.md (table1_learned block).
defaults:
  - override /mesh: paper
experiment: table1_learned
seeds: 3
baseline:
  mesh_method: cubes
sim:
  segmenter:
    kind: learned
hydra:
  sweeper:
    params:
      volunteer: v1,v2
      scan: breath_hold,free
