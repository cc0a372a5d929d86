# @package _global_
# Table I with the paper's network and schedule: PE L=10 + SIREN 6 x 256, batch = one slice,
# 1000 epochs, 256 x 256 frames. GPU only (about 100 h on a 2-core CPU).
#
#   python -m inrjax -m experiment=table1_paper
#
# On the device tool (no pymeshlab there): bash bench/gpu_table1.sh fits with cubes meshes and
#   returns fields.npz; re-mesh here with
#   python -m experiments.rescore multirun/table1_paper -- mesh.method=paper baseline.mesh_method=cubes
# Settings (session 15): lr 3e-5 with the gradient's global norm clipped to 1.0, a cosine decay
#   to lr x 0.01 over the 1000 epochs, and the lowest-loss epoch's parameters kept
#   (train.keep=best). With them the 256 px training loss falls to epoch 1000 without the rise
#   of lr 1e-4 (V1 free, means of 100 epochs: 0.0217, 0.0081, ..., 0.0066; 0.0057 kept at epoch
#   970; label cross-entropy 0.0008 over the last 100 epochs against lr 1e-4's 0.03-0.08).
# Runtime: fit 130 / 129 s free breathing (V1 / V2, 117 / 125 slices x 1000 epochs; H200,
#   2026-12-15, bench/NOTES.md session 15), 4.1 / 2.8 min a job; H100 133 s for V1 free;
#   breath-hold (189 / 206 slices) ~204 / 221 s on the H100 at session 13's settings.
# Numbers, free breathing, re-meshed with the paper chain (experiments/README.md "Table I (GPU,
#   paper preset)", block table1_paper), V1 / V2: INR roughness mean 0.459 / 0.402 mm
#   against compounding 0.313 / 0.314, ASSD 0.52 / 1.48 against 0.38 / 4.20 (V2's compounding
#   is split by an empty voxel plane between two kept frames), INR diameter error +0.49 / +0.38
#   mm (compounding +0.80 / +1.20): the diameter holds, the roughness does not. The INR's label
#   field is striped across the sweep: the exhale frames come in one bundle per breath, 3-6 mm
#   apart, and the planes constrain it only where they lie.
#   On 2 mm slabs (train.slab_mm=2.0, session 16, H200, all four cells; block
#   table1_paper_slab2): INR roughness mean 0.327 / 0.369 / 0.315 / 0.260 against compounding
#   0.341 / 0.313 / 0.341 / 0.322 (V1 BH, V1 free, V2 BH, V2 free): lower in three cells; ASSD
#   0.53 / 0.53 / 0.64 / 0.60 against 0.21 / 0.38 / 0.19 / 0.36, volume +5.1 / +4.3 / +6.4 /
#   +7.6 %, diameter error +3.70 / +1.21 / +4.01 / +2.44 mm. Fit 187 / 203 s breath-hold, 128 /
#   129 s free. The paper chain's per-slice hull spans the INR wall's bumps: its radius exceeds
#   the region's by 0.41-0.75 mm (hull_excess_mm in metrics.json; compounding 0.00).
#   Breath-hold cells on planes not yet run at these settings. Next on the GPU: the four slab
#   cells with sampling.supersample=3 (partial-volume sampling; CPU stand-ins, 64 px: volume
#   +7.2 -> +2.6 % free, +7.7 -> +5.1 % breath-hold, ASSD 1.40 -> 1.23 / 1.35 -> 1.22 mm).
#   Session 13 (lr 1e-4, all four cells): roughness 0.59 / 0.54 / 0.35 / 0.55 against 0.34 / 0.31 / 0.34 / 0.32 (V1 BH, V1 free, V2
#   BH, V2 free), ASSD 2.43 / 0.89 / 2.78 / 2.26 against 0.21 / 0.38 / 0.19 / 0.36 mm.
# History: lr 1e-3 (the paper's) does not train this network on our sweeps (CPU, 2026-12-14,
#   V1 breath-hold, 128 x 128 frames, first 10 of the 1000 epochs): the label cross-entropy stays
#   at the class prior (0.096 nats from epoch 2 on; first-layer omega0 = 1 does the same) and no
#   voxel reaches p = 0.5, so there is no mesh (metrics.json: label_collapsed). lr 1e-4 trains it,
#   and lr 3e-5 with a clip trains it best (above).
# inr.dtype=bfloat16 (bf16 hidden matmuls and activations, float32 weights) fits 2.4x faster than
#   tf32 on the H100 (1.10 vs 2.67 ms a slice step) with held-out Dice and PSNR within 1 % of
#   float32 after 2,000 steps (bench/NOTES.md, 2026-12-15); set here. inr.dtype=float32 for tf32.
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
