# @package _global_
# Table I with the learned segmenter (issue 11): the robot servos on the U-Net's masks and the
# INR and compounding train on them (sim.segmenter.kind=learned, the shipped checkpoint).
#
#   python -m inrjax -m experiment=table1_learned
#   python -m experiments.tables table1 multirun/table1_learned/<date>/<time>
#
# Runtime (2 shared CPU cores, fast preset, seeds 3, 2026-12-15): 8.2 min for the 4 jobs, the
#   learned segmenter's sweeps simulated in them. Measured (2 mm slabs, commit 78ba867): INR
#   roughness below compounding's and volume within 5 % in 4/4 cells; INR ASSD no worse in 2/4
#   (V1 0.27 vs 0.28 breath-hold, 0.35 vs 0.42 mm free; V2 0.26 +- 0.03 vs 0.24 and 0.344 +- 0.02
#   vs 0.341 mm, within the seed spread); maximum diameter +1.3 to +1.5 mm (compounding +1.0 to
#   +2.2); read by moment ellipses +0.7 to +0.9 mm (compounding +0.3 to +1.4).
#   With seeds=8 (12.8 min; `table1_learned_seeds8`): ASSD 3/4; V2 breath-hold fails beyond the
#   spread (0.26 +- 0.01 vs 0.24 mm).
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
