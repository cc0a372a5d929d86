# @package _global_
# Ablation (positional-encoding frequencies L) on V1, free breathing, exhale frames; 3 seeds vmapped inside each job
# (metrics are the seed mean ± std).
#
#   python -m inrjax -m experiment=ablate_encoding
#   python -m experiments.tables ablation multirun/ablate_encoding/<date>/<time>
#   python -m experiments.figures.ablations multirun/ablate_encoding/<date>/<time> --out results/figures/ablate_encoding.png
#
# Runtime: about 2.2 min per job on 2 shared CPU cores (3 seeds in one vmapped fit, cached
#   sweep; 2026-12-14). Expected numbers: results/experiments/ablate_encoding.md.
# Result (V1 free, whole-aneurysm sweep, 2026-12-15, 7e298e0): INR ASSD L = 0 0.38 mm (diameter
#   +0.72 mm), L = 4 0.48, L = 6 0.52 (+2.07), L = 10 0.69 (+2.73); L is chosen by select_encoding.
experiment: ablate_encoding
seeds: 3
hydra:
  sweeper:
    params:
      inr.num_freqs: 0,4,6,10
