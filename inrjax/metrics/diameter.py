"""Aneurysm (AAA) diameter: centreline of a tubular mesh and the maximum diameter in planes
orthogonal to it, the clinical measure (an oblique cut overstates it by 1/cos of the tilt).

Centreline: start from cross-sections across the principal axis, then iterate:
smooth the section centroids, resample by arc length, cut the mesh with planes
orthogonal to the local tangent, and take the centroids of those sections. The
diameter of a section is its maximum caliper (Feret) width; the aneurysm diameter
is the maximum over the centreline, away from the ends.
"""

from __future__ import annotations

import numpy as np
import trimesh
from scipy import ndimage
from scipy.spatial import ConvexHull, QhullError

from inrjax.types import Mesh


def _plane_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = np.eye(3)[int(np.argmin(np.abs(n)))]
    u = np.cross(n, a)
    u /= np.linalg.norm(u)
    return u, np.cross(n, u)


class _Slicer:
    """Plane sections of a mesh from its unique edges (vectorised, no per-face Python loop).

    A plane may cut the mesh in several loops (the vessel, a cap, a false-positive blob);
    the loops are told apart as connected components of the cut: crossing edges are the
    nodes and each crossed face joins its two crossing edges.
    """

    def __init__(self, tm: trimesh.Trimesh):
        self.v = np.asarray(tm.vertices, np.float64)
        self.e = np.asarray(tm.edges_unique, np.int64)
        self.face_edges = np.asarray(tm.faces_unique_edges, np.int64)  # [F, 3] into edges_unique

    def loops(self, origin: np.ndarray, normal: np.ndarray, r_max: float) -> list[np.ndarray]:
        """Cut points ``[P_k, 3]`` of each loop with a point within ``r_max`` mm of ``origin``,
        in order around the loop (on a watertight mesh each cut point has two neighbours)."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components, depth_first_order

        d = (self.v - origin) @ normal
        # 1e-12 mm: a vertex exactly on the plane counts as just above it (no double hits).
        d = np.where(d == 0.0, 1e-12, d)
        d0, d1 = d[self.e[:, 0]], d[self.e[:, 1]]
        x = d0 * d1 < 0
        if x.sum() < 3:
            return []
        node = -np.ones(len(self.e), np.int64)
        node[x] = np.arange(x.sum())
        v0, v1 = self.v[self.e[x, 0]], self.v[self.e[x, 1]]
        f = (d0[x] / (d0[x] - d1[x]))[:, None]
        p = v0 + f * (v1 - v0)
        fe = node[self.face_edges]  # [F, 3], -1 where the edge does not cross
        crossed = (fe >= 0).sum(1) == 2
        pairs = np.sort(fe[crossed], axis=1)[:, 1:]  # the two crossing edges of each crossed face
        n = len(p)
        graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
        _, comp = connected_components(graph, directed=False)
        near = np.linalg.norm(p - origin, axis=1) <= r_max
        starts = [int(np.flatnonzero(comp == c)[0]) for c in np.unique(comp[near])]
        return [p[depth_first_order(graph, i, directed=False, return_predecessors=False)] for i in starts]


def section(slicer: _Slicer, origin: np.ndarray, normal: np.ndarray, r_max: float = np.inf) -> dict | None:
    """Cross-section of the mesh by the plane (``origin``, ``normal``): the loop around ``origin``.

    Of the loops the plane cuts (within ``r_max`` of ``origin``), the one whose convex hull
    contains ``origin`` is taken, else the nearest one.

    Returns:
      ``None`` if the plane misses; else ``centroid [3]`` (area centroid of the loop's
      convex hull), ``diameter_mm`` (max caliper width of the hull), ``area_mm2`` (hull area),
      ``contains`` (whether ``origin`` lies inside the hull), ``ellipse_major_mm`` (major axis
      of the loop's own moment ellipse, :func:`moment_ellipse_axes`: the hull would ride on
      the tips of the bumps).
    """
    n = normal / np.linalg.norm(normal)
    u, v = _plane_basis(n)
    best = None
    for pts in slicer.loops(origin, n, r_max):
        if len(pts) < 3:
            continue
        q = np.stack([(pts - origin) @ u, (pts - origin) @ v], -1)
        try:
            hull = ConvexHull(q)
        except QhullError:  # a degenerate sliver of the cut
            continue
        inside = bool((hull.equations[:, 2] <= 0).all())  # origin (0, 0) against every hull edge
        dist = 0.0 if inside else float(np.linalg.norm(q, axis=1).min())
        if best is None or dist < best[0]:
            best = (dist, q[hull.vertices], inside, q)
    if best is None:
        return None
    _, poly, inside, loop = best
    area, c2, _ = polygon_moments(poly)
    diam = float(np.linalg.norm(poly[:, None] - poly[None], axis=-1).max())
    return {"centroid": origin + c2[0] * u + c2[1] * v, "diameter_mm": diam, "area_mm2": float(area),
            "contains": inside, "ellipse_major_mm": float(moment_ellipse_axes(loop)[0])}


def polygon_moments(poly: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Area, area centroid and central area covariance of a simple polygon.

    Written out (Green's theorem over the edges) because neither scipy nor trimesh gives the
    second moments of a planar polygon.

    Args:
      poly: ``[K, 2]`` vertices, mm, either orientation.
    Returns:
      ``area`` (mm^2, signed: positive counter-clockwise), ``centroid [2]``, ``cov [2, 2]`` (mm^2).
    """
    x, y = poly[:, 0], poly[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    cross = x * y1 - x1 * y
    area = 0.5 * cross.sum()
    c = np.array([((x + x1) * cross).sum(), ((y + y1) * cross).sum()]) / (6 * area)
    sxx = ((x * x + x * x1 + x1 * x1) * cross).sum() / (12 * area) - c[0] * c[0]
    syy = ((y * y + y * y1 + y1 * y1) * cross).sum() / (12 * area) - c[1] * c[1]
    sxy = ((x * y1 + 2 * x * y + 2 * x1 * y1 + x1 * y) * cross).sum() / (24 * area) - c[0] * c[1]
    return float(area), c, np.array([[sxx, sxy], [sxy, syy]])


def moment_ellipse_axes(poly: np.ndarray) -> np.ndarray:
    """Major and minor axis (mm) of the ellipse with the area second moments of a polygon.

    A filled ellipse of semi-axes a >= b has central second moments a^2/4 and b^2/4 along its
    axes, so the axes are 4 sqrt of the eigenvalues of the polygon's area covariance
    (:func:`polygon_moments`).

    Args:
      poly: ``[K, 2]`` vertices of a simple polygon, mm, either orientation.
    Returns:
      ``[2]``: major, minor axis, mm.
    """
    eig = np.linalg.eigvalsh(polygon_moments(poly)[2])
    return 4.0 * np.sqrt(np.clip(eig[::-1], 0.0, None))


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
    slicer = _Slicer(tm)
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


def max_diameter(mesh: Mesh, *, step_mm: float = 1.0, end_margin_mm: float | None = None, **kwargs) -> dict:
    """Maximum diameter (mm) in planes orthogonal to the centreline: the clinical AAA measure.

    Args:
      step_mm: centreline spacing, mm.
      end_margin_mm: ignore sections this close to either end of the centreline (default: the
        median section radius, where caps and cut ends distort the sections).
      **kwargs: passed to :func:`centreline`.
    Returns:
      ``max_diameter_mm``, ``location_mm [3]`` (centreline point of the maximum), ``s_mm [C]``,
      ``diameters_mm [C]`` (the profile; NaN inside the end margins), ``centreline [C, 3]``,
      ``max_ellipse_major_mm`` (the maximum of the sections' moment-ellipse major axes over
      the same profile: the noise-robust reading),
      ``at_end`` (bool: the maximum lies within one of its radii of the centreline's ends, so
      the widest part may lie beyond the mesh, e.g. a sweep that stopped on the aneurysm's
      shoulder; the value is then a lower bound and sensitive to where the mesh is cut).
    """
    cl = centreline(mesh, step_mm=step_mm, **kwargs)
    d = np.array([x["diameter_mm"] for x in cl["sections"]])
    s = cl["s_mm"]
    margin = 0.5 * float(np.median(d)) if end_margin_mm is None else float(end_margin_mm)
    inner = (s >= margin) & (s <= s[-1] - margin)
    if not inner.any():
        raise ValueError(f"mesh: centreline of {s[-1]:.3g} mm is shorter than twice the end margin {margin:.3g} mm")
    prof = np.where(inner, d, np.nan)
    i = int(np.nanargmax(prof))
    ellipse = np.array([x["ellipse_major_mm"] for x in cl["sections"]])[inner]
    at_end = bool(min(s[i], s[-1] - s[i]) < 0.5 * prof[i])
    return {
        "max_diameter_mm": float(prof[i]), "location_mm": cl["points"][i], "s_mm": s,
        "diameters_mm": prof, "centreline": cl["points"], "at_end": at_end,
        "max_ellipse_major_mm": float(ellipse.max()),
    }


def diameter_error(mesh: Mesh, true_max_diameter_mm: float, **kwargs) -> dict[str, float]:
    """Maximum-diameter error of ``mesh`` against the truth (mm), for ``metrics.json``: the
    caliper maximum (the headline) and the moment-ellipse reading (``ellipse_*``)."""
    md = max_diameter(mesh, **kwargs)
    got = md["max_diameter_mm"]
    return {
        "ellipse_max_diameter_mm": md["max_ellipse_major_mm"],
        "ellipse_diameter_error_mm": md["max_ellipse_major_mm"] - float(true_max_diameter_mm),
        "max_diameter_mm": got, "max_diameter_at_end": md["at_end"],
        "true_max_diameter_mm": float(true_max_diameter_mm),
        "diameter_error_mm": got - float(true_max_diameter_mm),
        "abs_diameter_error_mm": abs(got - float(true_max_diameter_mm)),
    }
