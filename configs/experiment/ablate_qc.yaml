# @package _global_
# Ablation (segmentation quality check) on V1, free breathing, exhale frames; 3 seeds vmapped inside each job
# (metrics are the seed mean ± std).
#
#   python -m inrjax -m experiment=ablate_qc
#   python -m experiments.tables ablation multirun/ablate_qc/<date>/<time>
#   python -m experiments.figures.ablations multirun/ablate_qc/<date>/<time> --out results/figures/ablate_qc.png
#
# Runtime: about 2.2 min per job on 2 shared CPU cores (3 seeds in one vmapped fit, cached
#   sweep; 2026-12-14). Expected numbers: results/experiments/ablate_qc.md.
# Result (V1 free, whole-aneurysm sweep, 2026-12-15, 2057c44): QC off INR ASSD 3.81 mm (Dice 0.79,
#   volume -30 %), qc=paper 5.65 mm (volume -58 %), the default neighbour-median QC 0.52 mm.
experiment: ablate_qc
seeds: 3
hydra:
  sweeper:
    params:
      qc: on,off,paper
