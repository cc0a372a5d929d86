# The paper's schedule: batch = one slice (all its pixels), 1000 epochs, Adam, lr 1e-3, constant,
# frames as planes. Only what differs from inrjax.inr.train.TrainConfig's defaults is set here.
# About 100 h on a 2-core CPU for a 300 x 256 x 256 sweep; use the GPU.
name: paper
batch: slice
steps_per_chunk: 1000
checkpoint_every: 10
