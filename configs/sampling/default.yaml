# 1 mm voxels, evaluated 65536 points a call (inrjax.sampling.fields.SamplingConfig's defaults).
# sampling.supersample > 1: average the field over s^3 points per voxel (partial volume), not its
# centre. table1_paper sets 3 (256 px GPU fits: volume +3..+15 % -> -3..+1 %). The default CPU run
# stays at 1: there 3 takes 213 s against 54 s for ASSD 0.424 vs 0.424 mm, ellipse diameter +0.65 vs +0.80 mm
{}
