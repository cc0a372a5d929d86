# @package _global_
# Frames as slabs, not planes, with perfect masks: Table I's free-breathing cells (V1, V2; every
# segmenter failure rate zero, as experiment=perfect_masks) with each training point moved off
# its frame's plane by a uniform offset within +-slab/2 along the frame normal (train.slab_mm;
# 0 is the paper). Between the exhale clusters the kept frames leave gaps of 4-5.4 mm along the
# vessel, where a fit of the plain INR is unconstrained: on V2 one seed in three lets the label
# collapse there (volume -8 %, HD95 12.9 mm). 3 fit seeds vmapped in each job.
#
#   python -m inrjax -m experiment=ablate_slab
#   python -m experiments.tables ablation multirun/ablate_slab/<date>/<time>
#
# Runtime (2 shared CPU cores, seeds 3, 2026-12-15): 12.0 min for the 8 jobs, the sweeps from
#   perfect_masks' cache. Result (that run): at 2 mm INR ASSD 0.29 / 0.29 mm (V1 / V2; planes
#   0.35 / 0.63, compounding 0.34 / 0.30) and no seed loses the vessel; 4 and 6 mm blur again
#   (V1 0.36, 0.40 mm).
defaults:
  - /experiment/perfect_masks
experiment: ablate_slab
hydra:
  sweeper:
    params:
      volunteer: v1,v2
      train.slab_mm: 0,2,4,6
