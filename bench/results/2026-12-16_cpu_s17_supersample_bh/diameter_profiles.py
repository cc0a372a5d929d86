import sys, numpy as np, trimesh
sys.path.insert(0, "/work/main")
from inrjax.metrics.diameter import max_diameter
d = sys.argv[1]
for name in ("truth_mesh.ply", "mesh.ply", "mesh_compounding.ply"):
    tm = trimesh.load(f"{d}/{name}")
    md = max_diameter(tm)
    s, p = md["s_mm"], md["diameters_mm"]
    cl = md["centreline"]
    i = int(np.nanargmax(p))
    print(f"{name:22s} len {s[-1]:.0f} mm  max {md['max_diameter_mm']:.2f} at s={s[i]:.0f} y={cl[i][1]:.0f} at_end={md['at_end']}  ends y {cl[0][1]:.0f}..{cl[-1][1]:.0f}")
    # top 5 diameters with positions
    order = np.argsort(-np.nan_to_num(p, nan=-1))[:5]
    print("   top:", [(round(float(p[j]),1), round(float(cl[j][1]),0)) for j in order])
