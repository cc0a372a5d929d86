# CPU preset: 1000 steps of 2048 random pixels over all training slices, cosine lr decay.
# The default job (48 frames of 64 x 64) fits in about 20 s on 2 CPU cores.
name: fast
batch: pixels
batch_size: 2048
steps: 1000
steps_per_chunk: 100
lr: 1.0e-3
lr_final_factor: 0.1
semantic_lambda: 1.0
# Each frame stands for a 2 mm slab: training points spread +-1 mm along the frame normal. Chosen on
# the tuning volunteers r1-r3 (experiment=select_slab: mean INR ASSD 0.59 mm at 0 -> 0.44 at 2 mm).
slab_mm: 2.0
checkpoint_every: 2
grad_clip_norm: 0.0  # > 0: clip the gradient's global norm to this before Adam (docs/bench-history.md, 2026-12-15 (b97717b): the paper network's loss spikes)
adam_eps: 1.0e-8  # Adam's epsilon (optax's default); larger caps the steps of rarely-moved coordinates (docs/bench-history.md, 2026-12-15 (0ad4b95))
keep: last  # the parameters the fit returns: last (the paper) | best (the lowest-loss epoch's) | ema (docs/bench-history.md, 2026-12-15 (7c6a204))
ema_decay: 0.999  # keep=ema: the moving average's decay per step
