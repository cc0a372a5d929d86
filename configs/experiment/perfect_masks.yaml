# @package _global_
# Table I's free-breathing cells with the segmenter's failure rates all zero, so every mask is
# the true label image of its frame: what is left of each error is the pipeline's own floor
# (pixel size, the exhale window's residual motion, meshing), not segmentation error.
#
#   python -m inrjax -m experiment=perfect_masks
#   python -m experiments.tables table1 multirun/perfect_masks/<date>/<time> --name perfect_masks --readme experiments/README.md
#
# Runtime (2 shared CPU cores, fast preset, seeds 3, 2026-12-15): 5.1 min of job time for the
#   2 jobs, each simulating its sweep first (about 1.5 min). Measured: INR diameter +1.34 (V1) and +1.00 mm (V2),
#   compounding +0.99 and +1.23 mm; so about 1 mm of the Table I diameter error is not the
#   segmenter's (experiments/README.md, perfect_masks block). Read by moment ellipses (no
#   extreme value of surface noise): INR +0.59 / +0.44 mm, compounding +0.15 / +0.26 mm.
defaults:
  - override /mesh: paper
experiment: perfect_masks
seeds: 3
baseline:
  mesh_method: cubes
sim:
  segmenter:
    drop_rate: 0.0
    under_rate: 0.0
    over_rate: 0.0
    fp_rate: 0.0
    jitter_px: 0.0
hydra:
  sweeper:
    params:
      volunteer: v1,v2
