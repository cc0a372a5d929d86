"""Per-slice boundary points of the label point cloud by a 2D convex hull (paper Sec. II-D).

The trained field is sampled densely into a label point cloud; slice by slice
across the sweep direction, the boundary is the convex hull of the slice's label
points (the aorta's cross-section is convex). Hull vertices are sparse, so the hull
polygon can be resampled along its perimeter to an even spacing.

From a volume, the slice's points are either the voxel centres above the level
(the paper's point cloud) or the sub-voxel iso-contour (``find_contours``), whose
hull is not pulled inward by half a voxel.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial import ConvexHull, QhullError
from skimage import measure

from inrjax.mesh.volume import LabelVolume, MeshingError


@dataclasses.dataclass(frozen=True)
class SliceBoundary:
    """Boundary points with their slices.

    Attributes:
      points: ``[M, 3]`` boundary points in world mm.
      slice_ids: ``[M]`` int, slice of each point (index into the per-slice arrays).
      sweep_axis: world axis (0, 1, 2) the slices are taken across.
      centroids_mm: ``[S, 3]`` centroid of each slice's hull polygon (NaN where a slice is empty).
      radii_mm: ``[S]`` equivalent-circle radius ``sqrt(area / pi)`` of each hull, mm (0 if empty).
    """

    points: np.ndarray
    slice_ids: np.ndarray
    sweep_axis: int
    centroids_mm: np.ndarray
    radii_mm: np.ndarray


def label_points(volume: LabelVolume, level: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """The label point cloud: voxel centres with ``prob > level``.

    Returns:
      ``(points [N, 3] mm, slice_ids [N] int)``, slice = index along ``volume.sweep_axis``.
    """
    ijk = np.argwhere(np.asarray(volume.prob) > level)
    if len(ijk) == 0:
        raise MeshingError(f"prob: no voxel above level {level}, the label point cloud is empty")
    return volume.index_to_world(ijk), ijk[:, volume.sweep_axis].astype(np.int64)


def contour_points(volume: LabelVolume, level: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """Sub-voxel iso-contour points of every slice across ``volume.sweep_axis``.

    Returns:
      ``(points [N, 3] mm, slice_ids [N] int)``.
    """
    ax = volume.sweep_axis
    prob = np.moveaxis(np.asarray(volume.prob, np.float64), ax, 0)
    others = [a for a in range(3) if a != ax]
    pts, ids = [], []
    for s in range(prob.shape[0]):
        sl = prob[s]
        if not sl.max() > level:
            continue
        # One voxel of background around the slice closes contours cut by the grid border.
        for c in measure.find_contours(np.pad(sl, 1), level):
            ijk = np.zeros((len(c), 3))
            ijk[:, ax] = s
            ijk[:, others[0]] = c[:, 0] - 1.0
            ijk[:, others[1]] = c[:, 1] - 1.0
            pts.append(ijk)
            ids.append(np.full(len(c), s, np.int64))
    if not pts:
        raise MeshingError(f"prob: no slice crosses level {level}, no boundary to take")
    return volume.index_to_world(np.concatenate(pts)), np.concatenate(ids)


def _resample_polygon(poly: np.ndarray, step: float) -> np.ndarray:
    """Points every ``<= step`` along the closed polygon ``poly [P, 2]`` (vertices kept)."""
    nxt = np.roll(poly, -1, axis=0)
    seg = np.linalg.norm(nxt - poly, axis=1)
    out = []
    for a, b, L in zip(poly, nxt, seg):
        m = max(1, int(np.ceil(L / step)))
        f = np.arange(m)[:, None] / m
        out.append(a + f * (b - a))
    return np.concatenate(out)


def hull_boundary(
    points: np.ndarray, slice_ids: np.ndarray, sweep_axis: int, resample_mm: float | None = None
) -> SliceBoundary:
    """Convex hull of every slice's points, in the plane across ``sweep_axis``.

    Args:
      points: ``[N, 3]`` label points in world mm.
      slice_ids: ``[N]`` int >= 0, slice of each point; a slice's points share (about) one
        coordinate along ``sweep_axis``, their mean is used for resampled points.
      sweep_axis: world axis the slices are taken across.
      resample_mm: if given, the hull polygon is resampled to points at most this far apart;
        otherwise its vertices (original points) are returned.
    Returns:
      :class:`SliceBoundary`; slices with fewer than 3 non-collinear points are skipped.
    Raises:
      MeshingError: on bad shapes or if no slice has a hull.
    """
    points = np.asarray(points, np.float64)
    slice_ids = np.asarray(slice_ids)
    if points.ndim != 2 or points.shape[1] != 3 or slice_ids.shape != (points.shape[0],):
        raise MeshingError(
            f"points/slice_ids: expected [N, 3] and [N], got {list(points.shape)} and {list(slice_ids.shape)}"
        )
    if len(points) == 0:
        raise MeshingError("points: the label point cloud is empty")
    if sweep_axis not in (0, 1, 2):
        raise MeshingError(f"sweep_axis: must be 0, 1 or 2, got {sweep_axis}")
    if slice_ids.min() < 0:
        raise MeshingError("slice_ids: must be >= 0")
    others = [a for a in range(3) if a != sweep_axis]
    S = int(slice_ids.max()) + 1
    centroids = np.full((S, 3), np.nan)
    radii = np.zeros(S)
    out_p, out_s = [], []
    order = np.argsort(slice_ids, kind="stable")
    bounds = np.searchsorted(slice_ids[order], np.arange(S + 1))
    for s in range(S):
        p = points[order[bounds[s] : bounds[s + 1]]]
        if len(p) < 3:
            continue
        q = p[:, others]
        try:
            hull = ConvexHull(q)
        except QhullError:  # collinear or coincident: no area, no boundary
            continue
        poly = q[hull.vertices]  # counter-clockwise
        area = hull.volume  # in 2D, Qhull's volume is the area
        x, y = poly[:, 0], poly[:, 1]
        cross = x * np.roll(y, -1) - np.roll(x, -1) * y
        cxy = np.array([(x + np.roll(x, -1)) @ cross, (y + np.roll(y, -1)) @ cross]) / (6.0 * area)
        coord = p[:, sweep_axis].mean()
        centroids[s, sweep_axis] = coord
        centroids[s, others] = cxy
        radii[s] = np.sqrt(area / np.pi)
        if resample_mm is None:
            bp = p[hull.vertices]
        else:
            r2 = _resample_polygon(poly, resample_mm)
            bp = np.empty((len(r2), 3))
            bp[:, sweep_axis] = coord
            bp[:, others] = r2
        out_p.append(bp)
        out_s.append(np.full(len(bp), s, np.int64))
    if not out_p:
        raise MeshingError("points: no slice has 3 or more non-collinear points, no hull to take")
    return SliceBoundary(np.concatenate(out_p), np.concatenate(out_s), sweep_axis, centroids, radii)


def area_radii(prob: np.ndarray, spacing_mm, axis: int, level: float = 0.5) -> np.ndarray:
    """Per slice across ``axis`` of ``prob [X, Y, Z]``, the radius (mm) of the circle with the area
    of ``prob > level`` (voxel count times the in-plane voxel area, ``spacing_mm [3]``): ``[S]``,
    0 where empty."""
    others = [a for a in range(3) if a != axis]
    area = (np.asarray(prob) > level).sum(axis=tuple(others)) * spacing_mm[others[0]] * spacing_mm[others[1]]
    return np.sqrt(area / np.pi)


def hull_excess_mm(hull_radii_mm: np.ndarray, area_radii_mm: np.ndarray) -> float:
    """Mean over slices of the hull's equivalent radius minus the region's (mm).

    The convex hull spans every bump of a slice's boundary, so a jagged boundary meshes larger
    than the region it bounds: this is how much, per slice, in radius. About 0.1-0.2 mm for a
    disc digitised on a 1 mm grid, 0 for a smooth convex region. Slices empty in either are
    skipped; NaN if all are.
    """
    h = np.asarray(hull_radii_mm, np.float64)
    a = np.asarray(area_radii_mm, np.float64)[: len(h)]
    h = h[: len(a)]
    ok = (h > 0) & (a > 0)
    return float(np.mean(h[ok] - a[ok])) if ok.any() else float("nan")
