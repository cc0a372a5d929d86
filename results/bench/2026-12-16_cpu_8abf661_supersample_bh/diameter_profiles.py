"""The widest sections of a run's meshes: ``python <this file> <run dir>`` from the repo root.

For the truth, the INR and the compounding mesh: centreline length, the maximum diameter with
its world y (mm) and ``at_end`` flag, the centreline's end points, and the five widest sections.
"""

import sys
from pathlib import Path

import numpy as np
import trimesh

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))
from inrjax.metrics.diameter import max_diameter  # noqa: E402

run = Path(sys.argv[1])
for name in ("truth_mesh.ply", "mesh.ply", "mesh_compounding.ply"):
    md = max_diameter(trimesh.load(run / name))
    s, prof, cl = md["s_mm"], md["diameters_mm"], md["centreline"]
    i = int(np.nanargmax(prof))
    print(f"{name:22s} len {s[-1]:.0f} mm  max {md['max_diameter_mm']:.2f} at s={s[i]:.0f} y={cl[i][1]:.0f} "
          f"at_end={md['at_end']}  ends y {cl[0][1]:.0f}..{cl[-1][1]:.0f}")
    widest = np.argsort(-np.nan_to_num(prof, nan=-1))[:5]
    print("   top:", [(round(float(prof[j]), 1), round(float(cl[j][1]), 0)) for j in widest])
