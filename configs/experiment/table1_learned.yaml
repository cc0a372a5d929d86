# @package _global_
# Table I with the learned segmenter (issue 11): the robot servos on the U-Net's masks and the
# INR and compounding train on them (sim.segmenter.kind=learned, the shipped checkpoint).
#
#   python -m inrjax -m experiment=table1_learned
#   python -m experiments.tables table1 multirun/table1_learned/<date>/<time> --name table1_learned --readme experiments/README.md
#
# Runtime (2 shared CPU cores, fast preset, seeds 3, 2026-12-15): 11.8 min of job time for the
#   4 jobs, the learned segmenter's sweeps simulated in them. Measured (that run): INR roughness
#   below compounding's and volume within 5 % in 4/4 cells; INR ASSD no worse in 2/4 (V1 0.26 vs
#   0.28 breath-hold, 0.41 vs 0.42 mm free; V2 0.25 vs 0.24, 0.46 vs 0.34 mm); maximum diameter
#   +1.1 to +1.5 mm (compounding +1.0 to +2.2); read by moment ellipses +0.67 to +1.02 mm
#   (compounding +0.28 to +1.44).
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
