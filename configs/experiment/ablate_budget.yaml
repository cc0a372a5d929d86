# @package _global_
# Training budget with perfect masks: Table I's free-breathing cells (V1, V2; every segmenter
# failure rate zero, as experiment=perfect_masks) fitted for 1,000, 4,000 and 12,000 optimiser
# steps of 2,048 pixels (the `fast` preset is 1,000: each training pixel is seen about 0.25
# times). Asks whether the INR's diameter excess is the fit's, not the pipeline's; 3 fit seeds
# vmapped in each job.
#
#   python -m inrjax -m experiment=ablate_budget
#   python -m experiments.tables selection multirun/ablate_budget/<date>/<time> --key train.steps --criterion abs_diameter_error_mm
#
# Runtime (2 shared CPU cores, seeds 3, 2026-12-15): 35.6 min of job time for the 6 jobs (fits
#   about 1, 4 and 10.5 min), the sweeps from perfect_masks' cache. Result (that run): ASSD falls
#   with the budget (V1 0.35 -> 0.28 mm, V2 0.63 -> 0.34 mm; compounding 0.34 / 0.30), the
#   diameter error does not (caliper +1.2 to +1.4 mm at every budget; moment ellipse +0.4 to
#   +1.0 mm): the INR's diameter excess is not under-training (results/experiments/ablate_budget.md).
defaults:
  - /experiment/perfect_masks
experiment: ablate_budget
hydra:
  sweeper:
    params:
      volunteer: v1,v2
      train.steps: 1000,4000,12000
