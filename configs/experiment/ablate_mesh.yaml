# @package _global_
# Ablation (surface extraction: Poisson (paper) vs marching cubes) on V1, free breathing, exhale frames; 3 seeds vmapped inside each job
# (metrics are the seed mean ± std).
#
#   python -m inrjax -m experiment=ablate_mesh
#   python -m experiments.tables ablation multirun/ablate_mesh/<date>/<time> --readme experiments/README.md
#   python -m experiments.figures.ablations multirun/ablate_mesh/<date>/<time> --out experiments/figures/ablate_mesh.png
#
# Runtime: EXPECTED_RUNTIME
# Expected: EXPECTED_NUMBERS
experiment: ablate_mesh
seeds: 3
hydra:
  sweeper:
    params:
      mesh: paper,cubes
