# @package _global_
# Paper Table I on simulated volunteers: V1, V2 x {breath-hold button, free breathing}. Each job
# scores the INR and conventional compounding ("no INR") of the same training frames:
# Laplacian roughness mean/median (the paper's rows) and, against the true aorta, ASSD, HD95,
# Dice, volume change and the aneurysm's maximum-diameter error. Breath-hold: every third kept
# frame trains (breathing=button); free breathing: frames within 0.4 s of each exhale minimum.
# Meshing as in the paper: the INR by per-slice hull + FPS + Poisson (mesh=paper), compounding,
# the conventional way, by marching cubes of its volume (ablate_mesh crosses the two).
#
#   python -m inrjax -m experiment=table1
#   python -m experiments.tables table1 multirun/table1/<date>/<time> --readme experiments/README.md
#
# Three fit seeds per job (seeds: 3, vmapped in one program): one fit's maximum diameter moves
#   by ~0.6 mm (sd) between seeds, so the tables give seed mean +- sd.
# Runtime (2 shared CPU cores, fast preset, seeds 3): 5.6 min of job time for the 4 jobs with
#   the sweeps cached; simulating a sweep first adds about 1 min (2026-12-14, commit 37b6544).
# Expected (that run; experiments/README.md has the whole table): Laplacian roughness mean,
#   compounding -> INR, 0.367 -> 0.178 (V1 breath-hold), 0.307 -> 0.222 (V1 free),
#   0.363 -> 0.186 (V2 breath-hold), 0.325 -> 0.194 mm (V2 free); INR ASSD 0.50-0.64 mm,
#   Dice 0.90-0.93; INR volume change -7 % (V2 free) to +4 %.
# The paper's schedule on the GPU: experiment=table1_paper.
defaults:
  - override /mesh: paper
experiment: table1
seeds: 3
baseline:
  mesh_method: cubes
hydra:
  sweeper:
    params:
      volunteer: v1,v2
      scan: breath_hold,free
