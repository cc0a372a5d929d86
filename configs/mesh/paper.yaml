# Paper meshing (Sec. II-D): per-slice convex-hull boundary, FPS to 4000 points, outward
# normals, screened Poisson (pymeshlab, depth 8), largest component.
method: paper
level: 0.5
fps_k: 4000
poisson_depth: 8
