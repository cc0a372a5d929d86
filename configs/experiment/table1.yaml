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
# Runtime: EXPECTED_RUNTIME
# Expected: EXPECTED_NUMBERS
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
