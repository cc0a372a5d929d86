# Paper meshing (Sec. II-D): per-slice convex-hull boundary, farthest-point sampling (FPS),
# outward normals, screened Poisson (pymeshlab, depth 8), largest component.
# FPS: the paper thins to 4000 points (fps_k). Here to one point per mm^2 of vessel surface
# (fps_spacing_mm: 1.0, the sampling grid's spacing), so the INR's Poisson mesh has edges like
# the 1 mm marching-cubes mesh of the compounding baseline: on the 84 mm aneurysm sweeps a fixed
# 4000 points give 1.6 mm edges, and the raw Laplacian roughness, which grows with edge length
# squared, would compare meshes of different resolution (V1 free breathing, one fit: 4000 points
# 0.475 mm at 1.58 mm edges; 1 mm spacing 0.285 mm at 0.92 mm edges; compounding 0.324 mm at
# 0.99 mm). fps_spacing_mm: null restores the paper's fixed count.
method: paper
fps_spacing_mm: 1.0
