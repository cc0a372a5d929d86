# "No INR" column: the same training frames' label masks compounded (linear splat, mean, hole
# filling) into the sampling grid, marching cubes at 0.5, scored with the same metrics.
enabled: true
interpolation: LINEAR
compounding: MEAN
fill_holes: true
