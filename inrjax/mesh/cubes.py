"""Marching cubes straight from the label-probability volume (the non-paper meshing path)."""

from __future__ import annotations

import numpy as np
import trimesh
from skimage import measure

from inrjax.mesh.volume import LabelVolume, MeshingError, finish_mesh
from inrjax.types import Mesh


def marching_cubes(volume: LabelVolume, level: float = 0.5, close: bool = True) -> tuple[Mesh, dict]:
    """Iso-surface ``prob = level`` of ``volume`` as a mesh in world mm (scikit-image).

    Args:
      volume: the label-probability volume; vertices land at ``origin + index * spacing``.
      level: iso-level of the boundary (0.5 for a probability).
      close: pad the volume by one voxel of zero probability, so an object touching the grid
        border (a tube cut by the sampling box) still gives a closed surface.
    Returns:
      ``(mesh, info)`` as :func:`inrjax.mesh.volume.finish_mesh`, the largest component kept.
    Raises:
      MeshingError: if the volume never crosses ``level``.
    """
    p = np.asarray(volume.prob, np.float32)
    origin = np.asarray(volume.origin_mm, float)
    spacing = np.asarray(volume.spacing_mm, float)
    if not (p.min() < level < p.max()):
        raise MeshingError(f"prob: never crosses level {level} (range [{p.min():.3g}, {p.max():.3g}])")
    if close:
        p = np.pad(p, 1, constant_values=0.0)
        origin = origin - spacing
    verts, faces, _, _ = measure.marching_cubes(p, level=level, spacing=tuple(spacing))
    tm = trimesh.Trimesh(vertices=verts + origin, faces=faces, process=True)
    return finish_mesh(tm)
