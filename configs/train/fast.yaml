# CPU preset: 1000 steps of 2048 random pixels over all training slices, cosine lr decay to 0.1 x.
# Only what differs from inrjax.inr.train.TrainConfig's defaults is set here.
# The default job (48 frames of 64 x 64) fits in about 20 s on 2 CPU cores.
name: fast
batch_size: 2048
steps: 1000
lr_final_factor: 0.1
# Each frame stands for a 2 mm slab: training points spread +-1 mm along the frame normal. Chosen on
# the tuning volunteers r1-r3 (experiment=select_slab: mean INR ASSD 0.59 mm at 0 -> 0.44 at 2 mm).
slab_mm: 2.0
checkpoint_every: 2
