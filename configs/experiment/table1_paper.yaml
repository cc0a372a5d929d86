# @package _global_
# Table I with the paper's network and schedule: PE L=10 + SIREN 6 x 256, batch = one slice,
# 1000 epochs, 256 x 256 frames. GPU only (about 100 h on a 2-core CPU).
#
#   python -m inrjax -m experiment=table1_paper
#
# On the device tool (no pymeshlab there): bash bench/gpu_table1.sh fits with cubes meshes and
#   returns fields.npz; re-mesh here with
#   python -m experiments.rescore multirun/table1_paper -- mesh.method=paper baseline.mesh_method=cubes
# Runtime, numbers: not measured yet (no GPU machine could be started on 2026-12-14, two sessions).
# Warning (CPU, 2026-12-14, V1 breath-hold, 128 x 128 frames, first 10 of the 1000 epochs): at
#   the paper's lr 1e-3 this network does not train on our sweeps: the label cross-entropy stays
#   at the class prior (0.096 nats from epoch 2 on; first-layer omega0 = 1 does the same) and no
#   voxel reaches p = 0.5, so there is no mesh (metrics.json: label_collapsed). At train.lr=1e-4
#   it trains (cross-entropy 0.004 after 10 epochs, still falling; ASSD 0.76 mm at that point).
#   Run both on the GPU: bash bench/gpu_table1.sh, then NAME=table1_paper_lr1e-4 EXTRA=train.lr=1e-4.
# inr.dtype=bfloat16 (bf16 hidden matmuls and activations, float32 weights) fits 2.4x faster than
#   tf32 on the H100 (1.10 vs 2.67 ms a slice step: ~330 s vs ~800 s for 300 slices x 1000
#   epochs) with held-out Dice and PSNR within 1 % of float32 (bench/NOTES.md, 2026-12-15).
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
