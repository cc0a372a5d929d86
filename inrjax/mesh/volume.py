"""The input of meshing: a label-probability volume on an axis-aligned world grid.

Voxel ``(i, j, k)`` has its centre at ``origin_mm + (i, j, k) * spacing_mm`` in world ``W``
(mm). ``sweep_axis`` is the grid axis closest to the sweep direction: the paper's
meshing (Sec. II-D) takes boundaries slice by slice across it.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import trimesh
from scipy import ndimage

from inrjax.data.masks import largest_component
from inrjax.types import Mesh


class MeshingError(ValueError):
    """Bad input to meshing, or a reconstruction that produced nothing; the message says which."""


@dataclasses.dataclass(frozen=True)
class LabelVolume:
    """Aorta probability on a grid.

    Attributes:
      prob: ``[X, Y, Z]`` float, probability of the aorta label in [0, 1] (any field whose
        ``level`` iso-surface is the boundary works, e.g. a softmax channel).
      origin_mm: ``[3]`` world position of the centre of voxel ``(0, 0, 0)``, mm.
      spacing_mm: ``[3]`` voxel size along the three grid axes, mm.
      sweep_axis: grid axis (0, 1, 2) along the sweep; slices are taken across it.
    """

    prob: np.ndarray
    origin_mm: np.ndarray
    spacing_mm: np.ndarray
    sweep_axis: int = 1

    def __post_init__(self) -> None:
        p = np.asarray(self.prob)
        if p.ndim != 3 or min(p.shape) < 2:
            raise MeshingError(f"prob: expected shape [X, Y, Z] with every side >= 2, got {list(p.shape)}")
        if not np.isfinite(p).all():
            raise MeshingError("prob: contains NaN or inf")
        o, s = np.asarray(self.origin_mm, float), np.asarray(self.spacing_mm, float)
        if o.shape != (3,) or s.shape != (3,):
            raise MeshingError(f"origin_mm/spacing_mm: expected [3], got {list(o.shape)}, {list(s.shape)}")
        if not (s > 0).all():
            raise MeshingError(f"spacing_mm: must be positive, got {s.tolist()}")
        if self.sweep_axis not in (0, 1, 2):
            raise MeshingError(f"sweep_axis: must be 0, 1 or 2, got {self.sweep_axis}")

    def index_to_world(self, ijk: np.ndarray) -> np.ndarray:
        """Continuous voxel indices ``[..., 3]`` -> world mm ``[..., 3]``."""
        return np.asarray(self.origin_mm, float) + np.asarray(ijk, float) * np.asarray(self.spacing_mm, float)


def finish_mesh(tm: trimesh.Trimesh) -> tuple[Mesh, dict]:
    """Keep the largest connected component, orient faces outward, and report.

    Returns:
      ``(mesh, info)``; info has ``watertight``, ``n_components`` (before keeping the
      largest), ``kept_face_fraction`` (the kept component's share of all faces: well under 1
      when the surface is split into large pieces, not just specks), ``n_vertices``,
      ``n_faces``, ``volume_mm3`` (NaN if not watertight).
    """
    if len(tm.faces) == 0:
        raise MeshingError("reconstruction produced an empty mesh")
    parts = tm.split(only_watertight=False)
    n_comp, n_faces_all = len(parts), len(tm.faces)
    if n_comp > 1:
        tm = max(parts, key=lambda m: len(m.faces))
    tm.remove_unreferenced_vertices()
    watertight = bool(tm.is_watertight)
    if watertight:
        trimesh.repair.fix_normals(tm)  # consistent winding, outward (positive volume)
    info = {
        "watertight": watertight, "n_components": int(n_comp),
        "kept_face_fraction": float(len(tm.faces) / n_faces_all), "n_vertices": int(len(tm.vertices)),
        "n_faces": int(len(tm.faces)), "volume_mm3": float(tm.volume) if watertight else float("nan"),
    }
    return Mesh.from_trimesh(tm), info


def vessel_only(volume: LabelVolume, level: float = 0.5) -> LabelVolume:
    """``volume`` with everything outside the vessel set to 0.

    The vessel is the largest 3D connected component of ``prob > level``, and within each
    slice across ``sweep_axis`` its largest 2D component. A per-slice convex hull of the raw
    point cloud would otherwise span any stray island (a false-positive blob a few mm off the
    aorta) and balloon the mesh. The kept region is dilated by one voxel so that the sub-voxel
    iso-contour around it is unchanged.
    """
    prob = np.asarray(volume.prob, np.float32)
    inside = prob > level
    if not inside.any():
        raise MeshingError(f"prob: no voxel above level {level}, nothing to mesh")
    keep = np.moveaxis(largest_component(inside, connectivity=1), volume.sweep_axis, 0)
    keep = np.stack([largest_component(sl, connectivity=1) for sl in keep])
    keep = np.moveaxis(keep, 0, volume.sweep_axis)
    grown = ndimage.binary_dilation(keep, iterations=1) & ~(inside & ~keep)
    return dataclasses.replace(volume, prob=np.where(grown, prob, 0.0).astype(np.float32))
