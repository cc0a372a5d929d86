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
slab_mm: 0.0  # frames as planes (the paper); > 0: points spread over a slab this thick (mm) along each frame normal
checkpoint_every: 2
