# @package _global_
# Real recordings without ground truth (issue 36): PLUS's SpinePhantom recording and the Ultra-NeRF synthetic
# sweep l2, each reconstructed by the INR and by compounding and scored on its held-out frames (every 4th):
# PSNR and SSIM of each method's prediction of the frame, on the pixels compounding covers.
#
#   python -m inrjax -m experiment=real_recordings
#   python -m experiments.tables real_recordings multirun/real_recordings/<date>/<time>
#
# Runtime (2 CPU cores, 2026-12-24, 91f2fa8): 17 min of job time for the 4 jobs. Expected (that run): held-out
# PSNR INR / compounding SpinePhantom 23.0 / 19.7 dB, Ultra-NeRF l2 28.0 / 28.7 dB; SSIM 0.64 / 0.70, 0.54 / 0.58
# (results/experiments/real_recordings.md).
# No breathing filter (neither recording has a breathing trace); three fit seeds a job (vmapped); the `fast`
# preset at its 1000 steps and at 10x that (both far below the paper's 1000 epochs, which need a GPU).
defaults:
  - override /breathing: none
experiment: real_recordings
seeds: 3
hydra:
  sweeper:
    params:
      data: plus_spine,ultranerf
      train.steps: 1000,10000
