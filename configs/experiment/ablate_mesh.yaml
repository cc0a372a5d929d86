# @package _global_
# Ablation (surface extraction: Poisson (paper) vs marching cubes, for the INR and compounding alike) on V1, free breathing, exhale frames; 3 seeds vmapped inside each job
# (metrics are the seed mean ± std).
#
#   python -m inrjax -m experiment=ablate_mesh
#   python -m experiments.tables ablation multirun/ablate_mesh/<date>/<time>
#   python -m experiments.figures.ablations multirun/ablate_mesh/<date>/<time> --out results/figures/ablate_mesh.png
#
# Runtime: about 2.2 min per job on 2 shared CPU cores (3 seeds in one vmapped fit, cached
#   sweep; 2026-12-14). Expected numbers: results/experiments/ablate_mesh.md.
# Result (V1 free, 2026-12-14, b47a383): roughness both Poisson compounding 0.276 vs INR 0.292 mm,
#   both marching cubes 0.324 vs 0.358 mm: the INR row's roughness gain in Table I is the meshing chain's.
experiment: ablate_mesh
baseline:
  mesh_method: null   # both methods meshed the same way in each job
seeds: 3
hydra:
  sweeper:
    params:
      mesh: paper,cubes
