"""Outward normals of the boundary point cloud (paper Sec. II-D, input of screened Poisson).

Direction: PCA of the ``k`` nearest neighbours (smallest-variance axis). Orientation:
the stacked slices describe a tube-like solid with centreline ``c(s)`` (slice
centroids) and radius profile ``r(s)``; the outward normal of such a surface of
revolution is along ``(p - c(s)) / |p - c(s)| - r'(s) e_s``, which also points the
right way at the caps (where ``r'`` is large). Each PCA normal is flipped to agree with it.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from inrjax.mesh.boundary import SliceBoundary
from inrjax.mesh.volume import MeshingError


def pca_normals(points: np.ndarray, k: int = 12) -> np.ndarray:
    """Unoriented unit normals ``[N, 3]``: smallest principal axis of each ``k``-neighbourhood."""
    points = np.asarray(points, np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 3:
        raise MeshingError(f"points: expected [N >= 3, 3], got {list(points.shape)}")
    k = min(k, len(points))
    _, nn = cKDTree(points).query(points, k=k)
    nb = points[nn] - points[nn].mean(axis=1, keepdims=True)
    _, vecs = np.linalg.eigh(np.einsum("nki,nkj->nij", nb, nb))
    return vecs[:, :, 0]  # eigh sorts ascending: column 0 is the normal


def outward_reference(points: np.ndarray, slice_ids: np.ndarray, boundary: SliceBoundary) -> np.ndarray:
    """Approximate outward directions ``[N, 3]`` from the slices' centreline and radius profile."""
    ax = boundary.sweep_axis
    ok = np.isfinite(boundary.centroids_mm[:, 0])
    s_idx = np.flatnonzero(ok)
    coord = boundary.centroids_mm[s_idx, ax]
    r = boundary.radii_mm[s_idx]
    if len(s_idx) > 1:
        # Beyond the first and last slice the solid closes: pad the profile with radius 0 one
        # slice step further out, so the end slices get an axial push outward.
        c = np.r_[2 * coord[0] - coord[1], coord, 2 * coord[-1] - coord[-2]]
        drds = np.gradient(np.r_[0.0, r, 0.0], c)[1:-1]
    else:
        drds = np.zeros(1)
    pos = np.searchsorted(s_idx, slice_ids)
    radial = points - boundary.centroids_mm[slice_ids]
    radial[:, ax] = 0.0
    # 1e-9 mm: a point on the centroid has no radial direction; the axial term decides.
    radial /= np.maximum(np.linalg.norm(radial, axis=1, keepdims=True), 1e-9)
    ref = radial
    ref[:, ax] = -drds[pos]
    return ref


def outward_normals(points: np.ndarray, slice_ids: np.ndarray, boundary: SliceBoundary, k: int = 12) -> np.ndarray:
    """Unit normals ``[N, 3]`` of ``points`` (a subset of ``boundary.points``), oriented outward.

    Args:
      points: ``[N, 3]`` boundary points, mm.
      slice_ids: ``[N]`` their slice ids (as in ``boundary``).
      boundary: the per-slice hull boundary they come from (centroids and radii).
      k: neighbourhood size for PCA.
    """
    n = pca_normals(points, k)
    ref = outward_reference(points, np.asarray(slice_ids), boundary)
    return n * np.where(np.einsum("ni,ni->n", n, ref) < 0, -1.0, 1.0)[:, None]
