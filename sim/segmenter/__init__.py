"""Segmenters of the simulated frames: the emulated one and the learned U-Net (data, training, metrics)."""
