# @package _global_
# Table I with the paper's network and schedule: PE L=10 + SIREN 6 x 256, batch = one slice,
# 1000 epochs, 256 x 256 frames. GPU only (about 100 h on a 2-core CPU).
#
#   python -m inrjax -m experiment=table1_paper
#
# On the device tool (no pymeshlab there): bash bench/gpu_table1.sh fits with cubes meshes and
#   returns fields.npz; re-mesh here (about 1 min for the four cells) with
#   python -m experiments.rescore multirun/table1_paper/<date>/<run> -- mesh.method=paper baseline.mesh_method=cubes
# Settings: lr 3e-5 with the gradient's global norm clipped to 1.0, a cosine decay to lr x 0.01
#   over the 1000 epochs, the lowest-loss epoch's parameters kept (train.keep=best,
#   2026-12-15, 7c6a204), bf16 hidden layers, and partial-volume sampling (sampling.supersample=3: the field
#   averaged over 27 points per 1 mm voxel, not read at its centre; 2026-12-16 (1b74aa3)).
# Runtime (NVIDIA H200, 2026-12-16, commit 40a6e4e, checkpoints on; docs/bench-history.md, 2026-12-16 (1b74aa3)):
#   fit 215 / 146 / 226 / 152 s (V1 breath-hold, V1 free, V2 breath-hold, V2 free: 189 / 117 /
#   206 / 125 training slices x 1000 epochs), 3.2-5.5 min a job with the sweep's simulation;
#   sampling at supersample=3 adds ~20 s. The H100 fits at about the same rate (V1 free 133 s
#   against the H200's 130 s, 2026-12-15 (7c6a204)).
# Expected (that run, re-meshed with the paper chain; results/experiments/table1_paper.md "Table I (GPU, paper
#   preset)"), compounding -> INR, V1 BH / V1 free / V2 BH / V2 free:
#   roughness mean 0.341 -> 0.321, 0.313 -> 0.429, 0.341 -> 0.318, 0.314 -> 0.306 mm (lower in
#   three cells; V1 free is rougher); ASSD 0.21 -> 0.27, 0.38 -> 0.54, 0.19 -> 0.23, 4.20 ->
#   1.03 mm (V2 free's compounding is split by an empty voxel plane between two kept frames);
#   INR volume +0.4 / +0.8 / +1.2 / -3.2 %; INR maximum-diameter error +0.40 / +0.09 / +1.03 /
#   -0.25 mm (compounding +0.52 / +0.80 / +1.41 / +1.20), by moment ellipses -0.16 / -0.39 /
#   +0.69 / -0.79.
#   The same fits read at voxel centres (sampling.supersample=1; block table1_paper_ss1): volume
#   +3.2 / +4.1 / +3.9 / +14.9 %, ASSD 0.38 / 0.57 / 0.34 / 1.62 mm, roughness 0.346 / 0.514 /
#   0.323 / 0.402, diameter +0.76 / +0.77 / +1.65 / +0.44 mm: supersampling improves every cell's
#   volume, ASSD and roughness.
# Open: the INR's label field is striped across a free-breathing sweep (the exhale frames come in
#   one bundle per breath, 3-6 mm apart, and the planes constrain it only where they lie). 2 mm
#   slabs (train.slab_mm=2.0, 2026-12-16 (4059688), at supersample=1; block table1_paper_slab2) lowered
#   V1 free's roughness to 0.369, still above compounding's 0.313; slabs with supersample=3 are
#   not yet run on the card.
# History: lr 1e-3 (the paper's) does not train this network on our sweeps (CPU, 2026-12-14,
#   V1 breath-hold, 128 x 128 frames, first 10 of the 1000 epochs): the label cross-entropy stays
#   at the class prior (0.096 nats from epoch 2 on; first-layer omega0 = 1 does the same) and no
#   voxel reaches p = 0.5, so there is no mesh (metrics.json: label_collapsed). lr 1e-4 trains it
#   but its loss rises after epoch 100 (2026-12-15, b97717b, block table1_paper_lr1e-4: roughness 0.59 /
#   0.54 / 0.35 / 0.55, ASSD 2.43 / 0.89 / 2.78 / 2.26 mm); lr 3e-5 with a clip trains it best.
# inr.dtype=bfloat16 (bf16 hidden matmuls and activations, float32 weights) fits 2.4x faster than
#   tf32 on the H100 (1.10 vs 2.67 ms a slice step) with held-out Dice and PSNR within 1 % of
#   float32 after 2,000 steps (docs/bench-history.md, 2026-12-15); set here. inr.dtype=float32 for tf32.
defaults:
  - override /inr: paper
  - override /train: paper
  - override /mesh: paper
experiment: table1_paper
# lr 1e-3 (the paper's) collapses this network on our sweeps, 1e-4 rises after epoch 100 (header);
# bf16 fits 2.4x faster, within 1 %
train:
  lr: 3.0e-5
  grad_clip_norm: 1.0
  lr_final_factor: 0.01
  keep: best
inr:
  dtype: bfloat16
baseline:
  mesh_method: cubes
# partial-volume sampling: volume change +3.2..+14.9 % -> -3.2..+1.2 % on the four cells (header)
sampling:
  supersample: 3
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
