# The paper's schedule: batch = one slice (all its pixels), 1000 epochs, Adam, lr 1e-3.
# About 100 h on a 2-core CPU for a 300 x 256 x 256 sweep; use the GPU.
name: paper
batch: slice
epochs: 1000
steps_per_chunk: 1000
lr: 1.0e-3
lr_final_factor: 1.0
semantic_lambda: 1.0
slab_mm: 0.0  # frames as planes (the paper); > 0: points spread over a slab this thick (mm) along each frame normal
checkpoint_every: 10
grad_clip_norm: 0.0  # > 0: clip the gradient's global norm to this before Adam (docs/bench-history.md, 2026-12-15 (b97717b): the paper network's loss spikes)
adam_eps: 1.0e-8  # Adam's epsilon (optax's default); larger caps the steps of rarely-moved coordinates (docs/bench-history.md, 2026-12-15 (0ad4b95))
keep: last  # the parameters the fit returns: last (the paper) | best (the lowest-loss epoch's) | ema (docs/bench-history.md, 2026-12-15 (7c6a204))
ema_decay: 0.999  # keep=ema: the moving average's decay per step
