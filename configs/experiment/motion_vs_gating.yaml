# @package _global_
# Issue 10: a breathing-aware 4D INR that uses every frame of a free-breathing sweep
# (breathing=motion: each frame mapped to the exhale reference by p - s_i w - delta_i, s_i from
# the probe trajectory, w and the smooth residuals delta_i learned; inrjax/inr/motion.py)
# against exhale gating (breathing=exhale, the paper) and no compensation (breathing=none), on
# V1, V2 and three random volunteers (r1-r3 = volunteer=random with seeds 1-3), free breathing,
# fast preset. Meshed and scored as Table I: the INR by the paper's chain (per-slice hull, FPS,
# Poisson), compounding of the same frames by marching cubes (motion: of the corrected poses).
#
#   python -m inrjax -m experiment=motion_vs_gating
#   python -m experiments.tables motion_vs_gating multirun/motion_vs_gating/<date>/<time> --readme experiments/README.md
#   python -m experiments.figures.motion multirun/motion_vs_gating/<date>/<time> --out experiments/figures/motion_vs_gating.png
#
# Runtime: see experiments/README.md (block motion_vs_gating) for the measured job time on
#   2 shared CPU cores; simulating a new volunteer's sweep adds about 1 min.
# Expected: filled in from the measured run (experiments/README.md).
defaults:
  - override /mesh: paper
  - override /scan: free
experiment: motion_vs_gating
baseline:
  mesh_method: cubes
hydra:
  sweeper:
    params:
      volunteer: v1,v2,r1,r2,r3
      breathing: motion,exhale,none
