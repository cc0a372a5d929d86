# 20000 surface samples for ASSD/HD95, 1 mm Dice voxels, Laplacian roughness of the wall with the
# 2 mm at the sweep's two ends (caps) left out: inrjax.metrics.scoring.MetricsConfig's defaults.
{}
