# "No INR" column: the same training frames' label masks compounded (linear splat, mean, hole
# filling) into the sampling grid, meshed and scored with the same metrics.
enabled: true
interpolation: LINEAR
compounding: MEAN
fill_holes: true
mesh_method: null   # null: as mesh.method; table1 meshes it by marching cubes, as conventional compounding is
