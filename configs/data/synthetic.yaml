# Analytic tube phantom (known radius, centreline, poses), scanned by a small convex probe.
kind: synthetic
num_frames: 48
width_px: 64
height_px: 64
length_mm: 96.0
radius_mm: 10.0
breathing_mm: 0.0
holdout_every: 4
