"""Centreline of a tubular mesh, by orthogonal cross-sections.

Start from cross-sections across the principal axis, then iterate: smooth the section
centroids, resample by arc length, cut the mesh with planes orthogonal to the local tangent,
and take the centroids of those sections.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from inrjax.metrics.cross_section import MeshSlicer, section
from inrjax.types import Mesh


def _resample(points: np.ndarray, step: float) -> np.ndarray:
    """Polyline ``points [C, 3]`` resampled every ``step`` mm of arc length (ends kept)."""
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))]
    m = max(2, int(np.round(s[-1] / step)) + 1)
    t = np.linspace(0.0, s[-1], m)
    return np.stack([np.interp(t, s, points[:, i]) for i in range(3)], -1)


def _longest_advancing(x: np.ndarray, min_step: float) -> np.ndarray:
    """Indices of the longest subsequence of ``x [n]`` that rises by more than ``min_step`` each
    step (an O(n^2) dynamic programme: n is a few hundred centreline points)."""
    n = len(x)
    if n == 0:
        return np.zeros(0, np.int64)
    length, prev = np.ones(n, np.int64), -np.ones(n, np.int64)
    for i in range(1, n):
        ok = np.flatnonzero(x[:i] < x[i] - min_step)
        if len(ok):
            j = ok[np.argmax(length[ok])]
            length[i], prev[i] = length[j] + 1, j
    out = [int(np.argmax(length))]
    while prev[out[-1]] >= 0:
        out.append(int(prev[out[-1]]))
    return np.array(out[::-1], np.int64)


def _end_frozen(points: np.ndarray, tangents: np.ndarray, end_mm: float) -> np.ndarray:
    """Unit tangents ``[C, 3]`` with those within ``end_mm`` of either end of the polyline
    replaced by the tangent of the nearest point further in.

    The reconstructions end where the sweep's first and last frames cut the vessel; near
    such a cut, sections tilted by a noisy end tangent cut the cut face itself and their
    centroids wander (most where the vessel widens at the cut, an aneurysm neck), so the
    centreline would erode from its ends on every pass.
    """
    t = tangents / np.linalg.norm(tangents, axis=1, keepdims=True)
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))]
    inner = np.flatnonzero((s >= end_mm) & (s <= s[-1] - end_mm))
    if len(inner) == 0:
        return t
    t = t.copy()
    t[: inner[0]] = t[inner[0]]
    t[inner[-1] + 1:] = t[inner[-1]]
    return t


def centreline(mesh: Mesh, step_mm: float = 1.0, iters: int = 2, smooth_mm: float = 4.0) -> dict:
    """Centreline of a tubular mesh.

    Args:
      mesh: closed or open tube, mm.
      step_mm: spacing of centreline points along the arc, mm.
      iters: refinement passes with orthogonal sections.
      smooth_mm: Gaussian smoothing (sigma, mm of arc) of the centroid sequence.
    Returns:
      ``points [C, 3]``, ``tangents [C, 3]`` (unit), ``s_mm [C]`` (arc length), and
      ``sections`` (list of :func:`section` results, None where a plane missed).
    """
    tm = mesh.to_trimesh() if isinstance(mesh, Mesh) else mesh
    if len(tm.faces) == 0:
        raise ValueError("mesh: has no faces")
    slicer = MeshSlicer(tm)
    v = slicer.v
    c0 = v.mean(0)
    axis = np.linalg.eigh(np.cov((v - c0).T))[1][:, -1]
    proj = (v - c0) @ axis
    s = np.arange(proj.min() + 0.5 * step_mm, proj.max(), step_mm)
    secs = [x for x in (section(slicer, c0 + t * axis, axis) for t in s) if x is not None]
    if len(secs) < 3:
        raise ValueError("mesh: fewer than 3 cross-sections along its principal axis; not a tube")
    pts = np.array([x["centroid"] for x in secs])
    # Orthogonal sections keep the cut points within twice the largest radius seen, so a
    # curved vessel passing near itself does not join the section.
    diam = [x["diameter_mm"] for x in secs]
    r_max = max(diam)
    for _ in range(iters + 1):
        pts = _resample(pts, step_mm)
        pts = ndimage.gaussian_filter1d(pts, smooth_mm / step_mm, axis=0, mode="nearest")
        tang = _end_frozen(pts, np.gradient(pts, axis=0), 0.5 * float(np.median(diam)))
        secs = [section(slicer, p, t, r_max) for p, t in zip(pts, tang)]
        # A true orthogonal section's centroid lies near the centreline point; one that jumped
        # further than a radius came from a plane tilted along the vessel (near a cut end).
        keep = np.array([x is not None and x["contains"] and np.linalg.norm(x["centroid"] - p) < 0.5 * r_max
                         for x, p in zip(secs, pts)])
        if keep.sum() < 3:
            raise ValueError("mesh: the centreline left the tube; is the mesh tubular?")
        new = pts.copy()
        new[keep] = [x["centroid"] for x, k in zip(secs, keep) if k]
        # The centreline advances along the vessel's principal axis: keep the longest run of
        # points that does (a hook forms where sections start to cut an end cap, and one
        # section tilted through an eccentric bulge can jump ahead of its neighbours).
        idx = np.flatnonzero(keep)
        keep[:] = False
        keep[idx[_longest_advancing(((new - c0) @ axis)[idx], 0.25 * step_mm)]] = True
        pts = new[keep]
        tang, secs = tang[keep], [x for x, k in zip(secs, keep) if k]
        diam = [x["diameter_mm"] for x in secs]
        r_max = max(diam)
    s_mm = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))]
    return {"points": pts, "tangents": tang, "s_mm": s_mm, "sections": secs}
