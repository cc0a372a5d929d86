# @package _global_
# Ablation (segmentation quality check) on V1, free breathing, exhale frames; 3 seeds vmapped inside each job
# (metrics are the seed mean ± std).
#
#   python -m inrjax -m experiment=ablate_qc
#   python -m experiments.tables ablation multirun/ablate_qc/<date>/<time> --readme experiments/README.md
#   python -m experiments.figures.ablations multirun/ablate_qc/<date>/<time> --out results/figures/ablate_qc.png
#
# Runtime: about 2.2 min per job on 2 shared CPU cores (3 seeds in one vmapped fit, cached
#   sweep; 2026-12-14). Expected numbers: the ablation tables of experiments/README.md.
experiment: ablate_qc
seeds: 3
hydra:
  sweeper:
    params:
      qc: on,off,paper
