# "No INR" column: the same training frames' label masks compounded (linear splat, mean, hole
# filling; on a grid finer than half a pixel compounded on a coarser multiple and interpolated
# onto it) into the sampling grid, meshed and scored with the same metrics.
enabled: true
mesh_method: cubes  # marching cubes of its volume, the conventional way (null: as mesh.method)
