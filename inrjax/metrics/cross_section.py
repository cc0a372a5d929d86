"""Cross-sections of a mesh by a plane: the cut loops, and the area, centroid, caliper width and
moment ellipse of the loop around a point."""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial import ConvexHull, QhullError


def _plane_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = np.eye(3)[int(np.argmin(np.abs(n)))]
    u = np.cross(n, a)
    u /= np.linalg.norm(u)
    return u, np.cross(n, u)


class MeshSlicer:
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


def section(slicer: MeshSlicer, origin: np.ndarray, normal: np.ndarray, r_max: float = np.inf) -> dict | None:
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
