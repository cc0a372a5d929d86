"""Laplacian surface roughness as the paper reports it (Sec. III), plus a volume check.

Uniform (umbrella) Laplacian of vertex ``i`` with neighbours ``N(i)``:
``L_i = (1/|N(i)|) sum_j v_j - v_i`` (mm). Roughness = mean and median of ``|L_i|``
over all vertices. ``|L_i|`` scales with edge length squared over curvature radius
(on a sphere of radius R its radial part is exactly ``mean_j |v_j - v_i|^2 / (2R)``),
and on an irregular mesh it also has a tangential part (the umbrella operator
is not purely normal); it is exactly ``l^2 / (2R)`` on a vertex-transitive sphere
mesh. It is also reported divided by the mean edge length, to compare meshes of
different resolution; and the volume change against a reference mesh, so a
method cannot look smooth by shrinking.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse

from inrjax.types import Mesh


def umbrella_laplacian(mesh: Mesh) -> np.ndarray:
    """Uniform Laplacian vectors ``[V, 3]`` (mm); isolated vertices get 0."""
    v = np.asarray(mesh.vertices, np.float64)
    f = np.asarray(mesh.faces, np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
        raise ValueError(f"mesh: expected vertices [V, 3] and faces [F >= 1, 3], got {list(v.shape)}, {list(f.shape)}")
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    e = np.unique(np.sort(e, axis=1), axis=0)
    n = len(v)
    A = sparse.coo_matrix((np.ones(2 * len(e)), (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])), shape=(n, n)).tocsr()
    deg = np.asarray(A.sum(axis=1)).ravel()
    mean_nb = (A @ v) / np.maximum(deg, 1.0)[:, None]  # max(.,1): isolated vertices divide by 1
    return np.where(deg[:, None] > 0, mean_nb - v, 0.0)


def mean_edge_length(mesh: Mesh) -> float:
    """Mean length of the unique edges, mm."""
    f = np.asarray(mesh.faces, np.int64)
    e = np.unique(np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1), axis=0)
    v = np.asarray(mesh.vertices, np.float64)
    return float(np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1).mean())


def mesh_volume(mesh: Mesh) -> float:
    """Signed enclosed volume, mm^3 (divergence theorem; positive for outward faces)."""
    t = np.asarray(mesh.vertices, np.float64)[np.asarray(mesh.faces, np.int64)]
    return float(np.einsum("ni,ni->n", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6.0)


def roughness(mesh: Mesh, reference: Mesh | None = None, *, end_axis: int | None = None,
              end_margin_mm: float = 0.0) -> dict[str, float]:
    """Paper roughness of ``mesh`` (Sec. III).

    Args:
      reference: mesh for the volume change.
      end_axis, end_margin_mm: leave out of the Laplacian statistics the vertices within
        ``end_margin_mm`` of the mesh's two ends along ``end_axis`` (the sweep axis): where a
        sweep starts and stops every method closes the vessel with an artificial cap, whose
        rim is a crease, not anatomy. ``None`` or 0: every vertex counts.
    Returns:
      ``laplacian_mean_mm``, ``laplacian_median_mm``: mean / median ``|L_i|``, mm;
      ``laplacian_mean_rel``, ``laplacian_median_rel``: the same over the mean edge length;
      ``mean_edge_mm``; ``volume_mm3``; with ``reference``: ``volume_change``
      ``(V - V_ref) / V_ref`` (dimensionless).
    """
    mag = np.linalg.norm(umbrella_laplacian(mesh), axis=1)
    if end_axis is not None and end_margin_mm > 0:
        x = np.asarray(mesh.vertices)[:, end_axis]
        wall = (x > x.min() + end_margin_mm) & (x < x.max() - end_margin_mm)
        if wall.any():
            mag = mag[wall]
    le = mean_edge_length(mesh)
    out = {
        "laplacian_mean_mm": float(mag.mean()), "laplacian_median_mm": float(np.median(mag)),
        "laplacian_mean_rel": float(mag.mean() / le), "laplacian_median_rel": float(np.median(mag) / le),
        "mean_edge_mm": le, "volume_mm3": mesh_volume(mesh),
    }
    if reference is not None:
        vref = mesh_volume(reference)
        if not abs(vref) > 0:
            raise ValueError("reference: mesh has zero volume, cannot compute volume change")
        out["volume_change"] = (out["volume_mm3"] - vref) / vref
    return out
