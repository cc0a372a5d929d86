# @package _global_
# Issue 10: a breathing-aware 4D INR that uses every frame of a free-breathing sweep
# (breathing=motion: each frame mapped to the exhale reference by p - s_i w - delta_i, s_i from
# the probe trajectory, w and the smooth residuals delta_i learned, w started from the shift
# along the vessel that the masks' calibre shows; inrjax/inr/motion.py, breathing/along_vessel.py)
# against exhale gating (breathing=exhale, the paper) and no compensation (breathing=none), on
# V1, V2 and three random volunteers (r1-r3 = volunteer=random with seeds 1-3), free breathing,
# fast preset. Meshed and scored as Table I: the INR by the paper's chain (per-slice hull, FPS,
# Poisson), compounding of the same frames by marching cubes (motion: of the corrected poses).
#
#   python -m inrjax -m experiment=motion_vs_gating
#   python -m experiments.tables motion_vs_gating multirun/motion_vs_gating/<date>/<time> --readme experiments/README.md
#   python -m experiments.figures.motion multirun/motion_vs_gating/<date>/<time> --out experiments/figures/motion_vs_gating.png
#
# Runtime (2 CPU cores shared with other jobs, 2026-12-14, commit 23f5850): 63 min of job time
#   for the 15 jobs run as two side-by-side multiruns (about 1.5-2.5 min a job on an idle
#   machine; a motion fit ~1.5x a gated one); simulating each new volunteer adds about 1 min.
# Measured (INR, experiments/README.md has the table; diameters re-scored with the measure of
#   cbdae71; motion rows with d1ae2ea, w started from the along-vessel estimate):
#   ASSD gating / no compensation / motion / oracle (breathing=motion_oracle, w = truth)
#   V1 0.61/0.97/0.44/0.43, V2 1.03/1.00/0.51/0.47, R1 0.47/1.37/0.47/0.45,
#   R2 0.71/0.82/0.44/0.44, R3 0.51/0.99/0.52/0.40 mm: motion beats gating on ASSD 4/5;
#   |diameter error| (own imaged region) gating/motion 0.08/0.10, 0.01/1.52, 3.12/2.17,
#   0.04/1.00, 2.97/0.03 mm: 2/5 (issue 10's 4/5 on both not met); against the whole sweep's
#   truth 4/5. Learned w: from the along-vessel start (V1, R2) the truth to 0.1 mm/mm; from 0
#   (V2, R1, R3: uniform calibre, estimate not informative) AP only, CC ~0.
#   The oracle (5 more jobs, ~4.5 min):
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
