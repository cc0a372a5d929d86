# @package _global_
# Ablation (training-frame stride) on V1, free breathing, exhale frames; 3 seeds vmapped inside each job
# (metrics are the seed mean ± std).
#
#   python -m inrjax -m experiment=ablate_stride
#   python -m experiments.tables ablation multirun/ablate_stride/<date>/<time>
#   python -m experiments.figures.ablations multirun/ablate_stride/<date>/<time> --out results/figures/ablate_stride.png
#
# Runtime: about 2.2 min per job on 2 shared CPU cores (3 seeds in one vmapped fit, cached
#   sweep; 2026-12-14). Expected numbers: results/experiments/ablate_stride.md.
# Result (V1 free, whole-aneurysm sweep, 2026-12-15, 2057c44): INR ASSD stride 1 (117 frames)
#   0.52 mm, stride 2 0.63, strides 3 and 4 about 0.95 mm.
experiment: ablate_stride
seeds: 3
hydra:
  sweeper:
    params:
      breathing.stride: 1,2,3,4
