# @package _global_
# Table I's free-breathing cells with the segmenter's failure rates all zero, so every mask is
# the true label image of its frame: what is left of each error is the pipeline's own floor
# (pixel size, the exhale window's residual motion, meshing), not segmentation error.
#
#   python -m inrjax -m experiment=perfect_masks
#   python -m experiments.tables table1 multirun/perfect_masks/<date>/<time>
#
# Runtime (2 shared CPU cores, fast preset, seeds 3, 2026-12-15): 4.7 min for the 2 jobs,
#   sweeps from the cache. Measured (2 mm slabs, commit 78ba867): INR diameter +0.76 (V1) and
#   +1.20 mm (V2), compounding +0.99 and +1.23 mm; read by moment ellipses (no extreme value of
#   surface noise) INR +0.36 / +0.74 mm, compounding +0.15 / +0.26 mm; INR ASSD 0.29 / 0.29 mm,
#   compounding 0.34 / 0.30 (results/experiments/perfect_masks.md, perfect_masks block).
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
