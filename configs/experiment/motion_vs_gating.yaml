# @package _global_
# Issue 10: a breathing-aware 4D INR that uses every frame of a free-breathing sweep
# (breathing=motion: each frame mapped to the exhale reference by p - s_i w - delta_i, s_i from
# the probe trajectory, w and the smooth residuals delta_i learned, w started from the images'
# estimate of the anatomy's shift along the vessel and AP; inrjax/inr/motion.py,
# breathing/along_vessel.py) against exhale gating (breathing=exhale, the paper) and no
# compensation (breathing=none), on V1, V2 and three random volunteers (r1-r3 =
# volunteer=random with seeds 1-3), free breathing, fast preset. Meshed and scored as Table I:
# the INR by the paper's chain (per-slice hull, FPS, Poisson), compounding of the same frames by
# marching cubes (motion: of the corrected poses).
#
#   python -m inrjax -m experiment=motion_vs_gating
#   python -m experiments.tables motion_vs_gating multirun/motion_vs_gating/<date>/<time> --readme experiments/README.md
#   python -m experiments.figures.motion multirun/motion_vs_gating/<date>/<time> --out experiments/figures/motion_vs_gating.png
#
# Runtime (2 CPU cores, 2026-12-14): about 35 s a motion job, 30 s a gated one, with the sweeps
#   cached and the compile cache warm (the 5 motion jobs: 2.9 min); simulating each new
#   volunteer adds about 1 min.
# Measured (INR, experiments/README.md has the tables; motion rows of session 5):
#   ASSD gating / no compensation / motion / oracle (breathing=motion_oracle, w = truth)
#   V1 0.61/0.97/0.47/0.43, V2 1.03/1.00/0.47/0.47, R1 0.47/1.37/0.44/0.45,
#   R2 0.71/0.82/0.46/0.44, R3 0.51/0.99/0.42/0.40 mm: motion beats gating on ASSD 5/5;
#   |diameter error| against the whole sweep's truth 5/5, against each method's own imaged
#   region 2/5 (gating's region stops short of the aneurysm); roughness 0.209-0.237 vs
#   gating's 0.175-0.225 mm. Held-out seeds 12-19: ASSD 7/8, diameter 8/8.
#   The oracle (5 more jobs, ~3 min):
#   python -m inrjax -m experiment=motion_vs_gating volunteer=v1,v2,r1,r2,r3 breathing=motion_oracle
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
