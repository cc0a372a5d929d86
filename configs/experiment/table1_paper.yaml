# @package _global_
# Table I with the paper's network and schedule: PE L=10 + SIREN 6 x 256, batch = one slice,
# 1000 epochs, 256 x 256 frames. GPU only (about 100 h on a 2-core CPU).
#
#   python -m inrjax -m experiment=table1_paper
#
# On the device tool (no pymeshlab there): bash bench/gpu_table1.sh fits with cubes meshes and
#   returns fields.npz; re-mesh here with
#   python -m experiments.rescore multirun/table1_paper -- mesh.method=paper baseline.mesh_method=cubes
# Runtime, numbers: not measured yet (no GPU machine could be started on 2026-12-14).
defaults:
  - override /inr: paper
  - override /train: paper
  - override /mesh: paper
experiment: table1_paper
baseline:
  mesh_method: cubes
sim:
  ultrasound:
    width_px: 256
    height_px: 256
    n_lines: 128
    n_samples: 384
hydra:
  sweeper:
    params:
      volunteer: v1,v2
      scan: breath_hold,free
