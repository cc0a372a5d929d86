# @package _global_
# Shrinks any run to seconds: `python -m inrjax debug=tiny`.
data:
  num_frames: 12
  width_px: 24
  height_px: 24
inr:
  num_freqs: 2
  depth: 2
  width: 16
train:
  batch_size: 128
  steps: 20
  steps_per_chunk: 10
  epochs: 2
sampling:
  spacing_mm: 3.0
progress: false
