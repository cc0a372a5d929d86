# "No INR" column: the same training frames' label masks compounded (linear splat, mean, hole
# filling) into the sampling grid, meshed and scored with the same metrics.
enabled: true
interpolation: LINEAR
compounding: MEAN
fill_holes: true
mesh_method: cubes  # marching cubes of its volume, the conventional way (null: as mesh.method)
