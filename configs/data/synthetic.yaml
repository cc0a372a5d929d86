# Analytic tube phantom (known radius, centreline, poses), scanned by a small convex probe:
# 48 frames of 64 x 64 over 96 mm, radius 10 mm (inrjax.data.source.DataConfig's defaults).
kind: synthetic
