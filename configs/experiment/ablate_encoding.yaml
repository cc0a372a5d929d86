# @package _global_
# Ablation (positional-encoding frequencies L) on V1, free breathing, exhale frames; 3 seeds vmapped inside each job
# (metrics are the seed mean ± std).
#
#   python -m inrjax -m experiment=ablate_encoding
#   python -m experiments.tables ablation multirun/ablate_encoding/<date>/<time> --readme experiments/README.md
#   python -m experiments.figures.ablations multirun/ablate_encoding/<date>/<time> --out results/figures/ablate_encoding.png
#
# Runtime: about 2.2 min per job on 2 shared CPU cores (3 seeds in one vmapped fit, cached
#   sweep; 2026-12-14). Expected numbers: the ablation tables of experiments/README.md.
experiment: ablate_encoding
seeds: 3
hydra:
  sweeper:
    params:
      inr.num_freqs: 0,4,6,10
