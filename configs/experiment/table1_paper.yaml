# @package _global_
# Table I with the paper's network and schedule: PE L=10 + SIREN 6 x 256, batch = one slice,
# 1000 epochs, 256 x 256 frames. GPU only (about 100 h on a 2-core CPU).
#
#   python -m inrjax -m experiment=table1_paper
#
# On the device tool (no pymeshlab there): bash bench/gpu_table1.sh fits with cubes meshes and
#   returns fields.npz; re-mesh here with
#   python -m experiments.rescore multirun/table1_paper -- mesh.method=paper baseline.mesh_method=cubes
# Runtime (H100 80GB, 2026-12-15, bench/NOTES.md session 13; through bench/gpu_table1.sh, one or
#   two cells per device call): fit 135 / 141 s free breathing (V1 / V2; 117 / 125 slices x 1000
#   epochs), 204 / 221 s breath-hold (189 / 206 slices); 3.2-5.2 min a job, 16.6 min for the four.
# Numbers (re-meshed with the paper chain; experiments/README.md "Table I (GPU, paper preset)"):
#   INR roughness mean 0.59 / 0.54 / 0.35 / 0.55 mm against compounding 0.34 / 0.31 / 0.34 / 0.32
#   (V1 BH, V1 free, V2 BH, V2 free), ASSD 2.43 / 0.89 / 2.78 / 2.26 against 0.21 / 0.38 / 0.19 /
#   0.36 mm: the paper's finding does not hold with this preset. Its training loss reaches its
#   minimum by epoch 50-100 and then rises steadily to epoch 1000 (label cross-entropy 10-20x,
#   intensity MSE back near its start), and the label field ends speckled. On the CPU (V1 free
#   breathing at 64 px) float32 rises as bf16 does, on slabs and with pixel batches too; lr 3e-5
#   falls 4x lower first, then spikes at epoch 54 (with a cosine decay too), and with
#   train.grad_clip_norm=1.0 does not spike by epoch 61. Continued to 200 epochs (session 14) it
#   falls to 0.0008-0.0010 but spikes every ~35 epochs, with a cosine decay too (bench/NOTES.md).
#   Next on the GPU: train.lr=3e-5 train.grad_clip_norm=1.0 train.lr_final_factor=0.01.
# History: lr 1e-3 (the paper's) does not train this network on our sweeps (CPU, 2026-12-14,
#   V1 breath-hold, 128 x 128 frames, first 10 of the 1000 epochs): the label cross-entropy stays
#   at the class prior (0.096 nats from epoch 2 on; first-layer omega0 = 1 does the same) and no
#   voxel reaches p = 0.5, so there is no mesh (metrics.json: label_collapsed). lr 1e-4 trains it,
#   so this experiment sets train.lr=1e-4.
# inr.dtype=bfloat16 (bf16 hidden matmuls and activations, float32 weights) fits 2.4x faster than
#   tf32 on the H100 (1.10 vs 2.67 ms a slice step) with held-out Dice and PSNR within 1 % of
#   float32 after 2,000 steps (bench/NOTES.md, 2026-12-15); set here. inr.dtype=float32 for tf32.
defaults:
  - override /inr: paper
  - override /train: paper
  - override /mesh: paper
experiment: table1_paper
# lr 1e-3 (the paper's) collapses this network on our sweeps (header); bf16 fits 2.4x faster, within 1 %
train:
  lr: 1.0e-4
inr:
  dtype: bfloat16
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
