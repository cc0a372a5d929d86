# Paper meshing (Sec. II-D): per-slice convex-hull boundary, FPS to 4000 points, outward
# normals, screened Poisson (pymeshlab, depth 8), largest component.
method: paper
level: 0.5
fps_k: 4000
fps_spacing_mm: null   # e.g. 1.0: one point per mm^2 of vessel surface instead of a fixed count
poisson_depth: 8
