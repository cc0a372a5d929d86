# "No INR" column: the same training frames' label masks compounded (linear splat, mean, hole
# filling) into the sampling grid, meshed and scored with the same metrics.
enabled: true
interpolation: LINEAR
compounding: MEAN
fill_holes: true
coarsen_to_pixels: true  # grid finer than half a pixel: compound on a coarser multiple, interpolate onto it
mesh_method: cubes  # marching cubes of its volume, the conventional way (null: as mesh.method)
