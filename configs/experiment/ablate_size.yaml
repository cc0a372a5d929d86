# @package _global_
# Ablation (SIREN depth and width) on V1, free breathing, exhale frames; 3 seeds vmapped inside each job
# (metrics are the seed mean ± std).
#
#   python -m inrjax -m experiment=ablate_size
#   python -m experiments.tables ablation multirun/ablate_size/<date>/<time>
#   python -m experiments.figures.ablations multirun/ablate_size/<date>/<time> --out results/figures/ablate_size.png
#
# Runtime: about 2.2 min per job on 2 shared CPU cores (3 seeds in one vmapped fit, cached
#   sweep; 2026-12-14). Expected numbers: results/experiments/ablate_size.md.
# Result (V1 free, whole-aneurysm sweep, 2026-12-15, ce21bcb): every 2- and 3-layer net and 6 x 64
#   train (INR ASSD 0.52-0.60 mm); 6 x 128 and 6 x 256 stay at the class prior (label_collapsed, no mesh).
experiment: ablate_size
seeds: 3
hydra:
  sweeper:
    params:
      inr.depth: 2,3,6
      inr.width: 64,128,256
