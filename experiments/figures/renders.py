"""Paper Figs. 6-7: 3D renders of every Table I cell's reconstructions beside the ground truth.

    python -m experiments.figures.renders multirun/table1/<date>/<time> --out results/figures/renders.png

One row per run, columns: ground truth (in the imaged region), compounding, INR. Reads the run's
``truth_mesh.ply``, ``mesh_compounding.ply`` and ``mesh.ply``; rendered offscreen with matplotlib
(flat Lambert shading), so no OpenGL is needed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from experiments.figures.common import METHOD_COLOURS, cell_label, plt, runs_and_out, save
from experiments.results import table1_order

PANELS = (("truth", "truth_mesh.ply"), ("compounding", "mesh_compounding.ply"), ("inr", "mesh.ply"))
MAX_FACES = 40000


def shaded(mesh: trimesh.Trimesh, colour: str, light=(0.3, -0.5, 0.8)) -> tuple[np.ndarray, np.ndarray]:
    """``(triangles [F, 3, 3] mm, face colours [F, 4])`` with Lambert shading; at most MAX_FACES faces."""
    faces = mesh.faces
    if len(faces) > MAX_FACES:  # an even subsample is enough at figure resolution
        faces = faces[np.linspace(0, len(faces) - 1, MAX_FACES).astype(int)]
    tri = mesh.vertices[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    lam = 0.35 + 0.65 * np.abs(n @ (np.asarray(light) / np.linalg.norm(light)))
    rgb = np.asarray(plt.matplotlib.colors.to_rgb(colour))
    return tri, np.concatenate([lam[:, None] * rgb, np.ones((len(lam), 1))], axis=1)


def main(argv=None) -> None:
    runs, out = runs_and_out(argv, __doc__, "results/figures/renders.png")
    runs = table1_order(runs)
    fig = plt.figure(figsize=(10, 3.2 * len(runs)))
    for i, r in enumerate(runs):
        truth_path = r.path / "truth_mesh.ply"
        box = trimesh.load(truth_path).bounds if truth_path.exists() else None
        for j, (name, fname) in enumerate(PANELS):
            ax = fig.add_subplot(len(runs), 3, 3 * i + j + 1, projection="3d")
            ax.set_title(f"{cell_label(r)}: {name}" if j == 0 else name, fontsize=8)
            path = Path(r.path) / fname
            if not path.exists():
                ax.text2D(0.3, 0.5, "no mesh", transform=ax.transAxes)
                ax.set_axis_off()
                continue
            mesh = trimesh.load(path)
            tri, col = shaded(mesh, METHOD_COLOURS[name])
            ax.add_collection3d(Poly3DCollection(tri, facecolors=col, linewidths=0))
            lo, hi = box if box is not None else mesh.bounds
            ax.set_xlim(lo[0], hi[0]); ax.set_ylim(lo[1], hi[1]); ax.set_zlim(lo[2], hi[2])  # noqa: E702
            ax.set_box_aspect(hi - lo)
            ax.view_init(elev=15, azim=-60)
            ax.set_xlabel("x", fontsize=6); ax.set_ylabel("y (cc)", fontsize=6); ax.set_zlabel("z", fontsize=6)  # noqa: E702
            ax.tick_params(labelsize=5)
    print(save(fig, out, dpi=110))


if __name__ == "__main__":
    main()
