# @package _global_
# Ablation (exhale window half-width (s)) on V1, free breathing, exhale frames; 3 seeds vmapped inside each job
# (metrics are the seed mean ± std).
#
#   python -m inrjax -m experiment=ablate_window
#   python -m experiments.tables ablation multirun/ablate_window/<date>/<time>
#   python -m experiments.figures.ablations multirun/ablate_window/<date>/<time> --out results/figures/ablate_window.png
#
# Runtime: about 2.2 min per job on 2 shared CPU cores (3 seeds in one vmapped fit, cached
#   sweep; 2026-12-14). Expected numbers: results/experiments/ablate_window.md.
# Result (V1 free, whole-aneurysm sweep, 2026-12-15, 2057c44): INR ASSD +-0.2 s 1.01 mm (diameter
#   +8.1 mm), +-0.4 s (default) 0.52, +-0.6 s and +-0.8 s 0.50 mm.
experiment: ablate_window
seeds: 3
hydra:
  sweeper:
    params:
      breathing.half_window_s: 0.2,0.4,0.6,0.8
