"""Accuracy against ground truth: ASSD, HD95 and Dice of the voxelised solids (mm).

Surface distances: each surface is sampled area-uniformly (fixed seed); a sample's
distance to the other surface is the exact point-to-triangle distance to the
candidate faces of its nearest dense samples there (a KD-tree prefilter, no
R-tree needed), so the result does not carry the sampling step as a bias (a missed
nearest face costs well under a micrometre on smooth meshes).
ASSD = mean of both directed mean distances; HD95 = the larger of the two directed
95th percentiles (the MONAI convention).

Dice: both closed meshes are voxelised on one grid by ray parity along z
(scan-line rasterisation of the triangles, vectorised in numpy); Dice =
``2 |A & B| / (|A| + |B|)``.
"""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from inrjax.types import Mesh


def _as_trimesh(m) -> trimesh.Trimesh:
    tm = m.to_trimesh() if isinstance(m, Mesh) else m
    if len(tm.faces) == 0:
        raise ValueError("mesh: has no faces")
    return tm


def point_to_mesh_distance(points: np.ndarray, mesh, n_candidates: int = 12, n_dense: int = 50_000, seed: int = 0) -> np.ndarray:
    """Unsigned distance ``[P]`` (mm) from ``points [P, 3]`` to the surface of ``mesh``.

    Candidate faces are those of the ``n_candidates`` nearest of ``n_dense`` area-uniform
    samples plus the face centroids; exact when the nearest face is among them, which holds
    unless faces are much larger than the sample spacing.
    """
    tm = _as_trimesh(mesh)
    pts = np.asarray(points, np.float64)
    smp, fid = trimesh.sample.sample_surface(tm, n_dense, seed=seed)
    ref = np.concatenate([smp, tm.triangles_center])
    ref_f = np.concatenate([fid, np.arange(len(tm.faces))])
    k = min(n_candidates, len(ref))
    _, nn = cKDTree(ref).query(pts, k=k)
    nn = nn.reshape(len(pts), k)
    cand = ref_f[nn]  # [P, k]
    tri = tm.triangles[cand.ravel()]
    q = np.repeat(pts, k, axis=0)
    cp = trimesh.triangles.closest_point(tri, q)
    d = np.linalg.norm(cp - q, axis=1).reshape(len(pts), k)
    return d.min(axis=1)


def surface_distances(a, b, n_samples: int = 20_000, seed: int = 0) -> dict[str, float]:
    """ASSD and HD95 between the surfaces of meshes ``a`` and ``b`` (mm).

    Returns:
      ``assd_mm``, ``hd95_mm``, ``hd_mm`` (max of the sampled distances), and the directed
      means ``mean_a_to_b_mm``, ``mean_b_to_a_mm``.
    """
    ta, tb = _as_trimesh(a), _as_trimesh(b)
    pa, _ = trimesh.sample.sample_surface(ta, n_samples, seed=seed)
    pb, _ = trimesh.sample.sample_surface(tb, n_samples, seed=seed + 1)
    dab = point_to_mesh_distance(pa, tb, seed=seed + 2)
    dba = point_to_mesh_distance(pb, ta, seed=seed + 3)
    return {
        "assd_mm": float(0.5 * (dab.mean() + dba.mean())),
        "hd95_mm": float(max(np.percentile(dab, 95), np.percentile(dba, 95))),
        "hd_mm": float(max(dab.max(), dba.max())),
        "mean_a_to_b_mm": float(dab.mean()), "mean_b_to_a_mm": float(dba.mean()),
    }


def voxelize(mesh, origin_mm: np.ndarray, spacing_mm: float, shape: tuple[int, int, int]) -> np.ndarray:
    """``[X, Y, Z]`` bool occupancy of a closed ``mesh`` at voxel centres ``origin + ijk * spacing``.

    Ray parity along z: each triangle is rasterised onto the (x, y) columns it covers, its
    z at each column is a crossing, and a voxel centre is inside if an odd number of
    crossings lie below it. Columns are offset by an irrational fraction of a voxel so rays
    never pass exactly through an edge or vertex of a grid-aligned mesh.
    """
    tm = _as_trimesh(mesh)
    o = np.asarray(origin_mm, np.float64)
    h = float(spacing_mm)
    nx, ny, nz = shape
    # 1e-4 voxel times irrationals: far below the voxel, breaks exact ties with mesh edges.
    jit = np.array([np.sqrt(2.0), np.sqrt(3.0)]) * 1e-4 * h
    tri = tm.triangles  # [F, 3, 3]
    xy = (tri[..., :2] - o[:2] - jit) / h  # column coordinates
    i0 = np.clip(np.ceil(xy[..., 0].min(1)), 0, nx).astype(np.int64)
    i1 = np.clip(np.floor(xy[..., 0].max(1)), -1, nx - 1).astype(np.int64)
    j0 = np.clip(np.ceil(xy[..., 1].min(1)), 0, ny).astype(np.int64)
    j1 = np.clip(np.floor(xy[..., 1].max(1)), -1, ny - 1).astype(np.int64)
    wi, wj = np.maximum(i1 - i0 + 1, 0), np.maximum(j1 - j0 + 1, 0)
    cnt = wi * wj
    counts = np.zeros((nx, ny, nz + 1), np.int32)
    if cnt.sum() > 0:
        f = np.repeat(np.arange(len(tri)), cnt)
        start = np.repeat(np.cumsum(cnt) - cnt, cnt)
        local = np.arange(cnt.sum()) - start
        ci = i0[f] + local // wj[f]
        cj = j0[f] + local % wj[f]
        p = np.stack([ci, cj], -1).astype(np.float64)
        a, b, c = xy[f, 0], xy[f, 1], xy[f, 2]
        # Barycentric coordinates of the column in the projected triangle.
        det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
        ok = det != 0  # edge-on triangles are never crossed by a z ray
        det = np.where(ok, det, 1.0)
        l1 = ((p[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (p[:, 1] - a[:, 1])) / det
        l2 = ((b[:, 0] - a[:, 0]) * (p[:, 1] - a[:, 1]) - (p[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])) / det
        inside = ok & (l1 >= 0) & (l2 >= 0) & (l1 + l2 <= 1)
        z = tri[f, 0, 2] + l1 * (tri[f, 1, 2] - tri[f, 0, 2]) + l2 * (tri[f, 2, 2] - tri[f, 0, 2])
        kz = np.clip(np.ceil((z - o[2]) / h), 0, nz).astype(np.int64)  # first voxel above the crossing
        np.add.at(counts, (ci[inside], cj[inside], kz[inside]), 1)
    return (np.cumsum(counts, axis=2)[..., :nz] % 2) == 1


def dice(a, b, spacing_mm: float | None = None, max_voxels_per_axis: int = 96) -> dict[str, float]:
    """Dice of the voxelised solids of closed meshes ``a`` and ``b`` on a common grid.

    Args:
      spacing_mm: voxel size; ``None``: the union bounding box's longest side over
        ``max_voxels_per_axis``.
    Returns:
      ``dice``, ``volume_a_mm3``, ``volume_b_mm3`` (voxel counts times voxel volume), ``spacing_mm``.
    """
    ta, tb = _as_trimesh(a), _as_trimesh(b)
    lo = np.minimum(ta.bounds[0], tb.bounds[0])
    hi = np.maximum(ta.bounds[1], tb.bounds[1])
    h = float(spacing_mm) if spacing_mm else float((hi - lo).max() / max_voxels_per_axis)
    shape = tuple(int(s) for s in np.ceil((hi - lo) / h).astype(int) + 2)
    origin = lo - 0.5 * h
    va = voxelize(ta, origin, h, shape)
    vb = voxelize(tb, origin, h, shape)
    sa, sb = int(va.sum()), int(vb.sum())
    if sa + sb == 0:
        raise ValueError("dice: both voxelised solids are empty (open or inverted meshes?)")
    return {
        "dice": 2.0 * float((va & vb).sum()) / (sa + sb),
        "volume_a_mm3": sa * h**3, "volume_b_mm3": sb * h**3, "spacing_mm": h,
    }


def accuracy(mesh: Mesh, truth: Mesh, n_samples: int = 20_000, dice_spacing_mm: float | None = None) -> dict[str, float]:
    """ASSD, HD95 and Dice of ``mesh`` against ``truth``: one dict for ``metrics.json``."""
    out = surface_distances(mesh, truth, n_samples=n_samples)
    out.update({k if k == "dice" else f"dice_{k}": v for k, v in dice(mesh, truth, dice_spacing_mm).items()})
    return out
