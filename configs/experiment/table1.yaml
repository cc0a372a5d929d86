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
# Runtime (2 shared CPU cores, fast preset): 3.8 min of job time for the 4 jobs with the sweeps
#   cached; simulating the 4 sweeps first adds about 3 min each (2026-12-14, commit 2a283fd6).
# Expected (that run; experiments/README.md has the whole table): Laplacian roughness mean,
#   compounding -> INR, 0.367 -> 0.179 (V1 breath-hold), 0.307 -> 0.218 (V1 free),
#   0.363 -> 0.180 (V2 breath-hold), 0.325 -> 0.175 mm (V2 free); INR ASSD 0.50-1.03 mm,
#   Dice 0.84-0.93; INR volume change -19 % (V2 free) to +2 %.
# The paper's schedule on the GPU: experiment=table1_paper.
defaults:
  - override /mesh: paper
experiment: table1
baseline:
  mesh_method: cubes
hydra:
  sweeper:
    params:
      volunteer: v1,v2
      scan: breath_hold,free
