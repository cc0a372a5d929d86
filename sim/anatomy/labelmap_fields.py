"""The label-map volunteer's fields on the host (mm): the skin height map and the aorta's
signed distance on a fine axis-aligned grid (steps 4 and 5 of
:func:`sim.anatomy.labelmap_load.load_volunteer`).

  - Skin: the top of the body outline per ``(x, y)`` column (sub-voxel, from the linearly
    interpolated mask), or, without a body label, a quadratic dome fitted over the tops of
    all labelled structures and lifted by ``fitted_wall_mm``; lightly smoothed.
  - Aorta sdf: the mask (largest component) is blurred (Gaussian, ``smooth_mm``) and
    resampled trilinearly, so its 0.5 level is a sub-voxel surface without stair steps; the
    signed Euclidean distance to that level set is taken on the fine grid and smoothed by
    one grid step.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

# Largest fine sdf grid accepted (voxels; 4 bytes each on the host and the device).
MAX_SDF_VOXELS = 200_000_000



def _voxel_corners(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``[8, 3]`` corners of the index box ``[lo, hi]`` widened by half a voxel."""
    c = np.array(np.meshgrid(*[[a - 0.5, b + 0.5] for a, b in zip(lo, hi)], indexing="ij"))
    return c.reshape(3, -1).T


def index_bbox(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inclusive index bounds ``(lo [3], hi [3])`` of a non-empty mask."""
    lo, hi = [], []
    for ax in range(3):
        hit = np.flatnonzero(mask.any(axis=tuple(a for a in range(3) if a != ax)))
        lo.append(hit[0])
        hi.append(hit[-1])
    return np.array(lo), np.array(hi)


def index_mean(mask: np.ndarray) -> np.ndarray:
    """``[3]`` mean voxel index of a mask, from its marginals (no index arrays)."""
    n = mask.sum()
    return np.array([(mask.sum(axis=tuple(a for a in range(3) if a != ax)) * np.arange(mask.shape[ax])).sum() / n
                     for ax in range(3)])


def _sample_grid(volume: np.ndarray, voxel_T_patient: np.ndarray, axes, slab: int = 8) -> np.ndarray:
    """Trilinear ``volume`` (0 outside) on the patient grid ``axes = (xs, ys, zs)`` (mm) ->
    ``[X, Y, Z]`` float32, in slabs of ``slab`` x-planes (bounded memory)."""
    xs, ys, zs = (np.asarray(a, np.float64) for a in axes)
    M, t = voxel_T_patient[:3, :3], voxel_T_patient[:3, 3]
    out = np.empty((len(xs), len(ys), len(zs)), np.float32)
    yz = M[:, 1, None, None] * ys[:, None] + M[:, 2, None, None] * zs[None, :] + t[:, None, None]  # [3, Y, Z]
    for i in range(0, len(xs), slab):
        c = M[:, 0, None, None, None] * xs[None, i:i + slab, None, None] + yz[:, None]  # [3, x, Y, Z]
        out[i:i + slab] = ndimage.map_coordinates(volume, c, order=1, mode="constant", cval=0.0,
                                                  output=np.float32, prefilter=False)
    return out


def skin_heights(body: np.ndarray, voxel_T_patient: np.ndarray, step_xy: float, step_z: float):
    """Top of the body outline per patient column: ``(z [Sx, Sy] (NaN: no body), origin [2])``.

    The mask is interpolated trilinearly and the top 0.5 crossing found by linear
    interpolation along z, so heights are sub-voxel.
    """
    patient_T_voxel = np.linalg.inv(voxel_T_patient)
    lo, hi = index_bbox(body)
    c = _voxel_corners(lo, hi) @ patient_T_voxel[:3, :3].T + patient_T_voxel[:3, 3]
    pmin, pmax = c.min(0), c.max(0)
    xs = np.arange(pmin[0], pmax[0] + step_xy, step_xy)
    ys = np.arange(pmin[1], pmax[1] + step_xy, step_xy)
    zs = np.arange(pmin[2] - step_z, pmax[2] + 2 * step_z, step_z)
    occ = _sample_grid(body.view(np.uint8), voxel_T_patient, (xs, ys, zs))  # bool as 0/1, no copy
    above = occ >= 0.5
    has = above.any(-1)
    k = len(zs) - 1 - np.argmax(above[..., ::-1], axis=-1)  # top sample inside
    k1 = np.minimum(k + 1, len(zs) - 1)
    o0 = np.take_along_axis(occ, k[..., None], -1)[..., 0]
    o1 = np.take_along_axis(occ, k1[..., None], -1)[..., 0]
    frac = np.where(o0 > o1, (o0 - 0.5) / np.maximum(o0 - o1, 1e-6), 0.0)  # 1e-6: flat top
    heights = np.where(has, zs[k] + frac * step_z, np.nan).astype(np.float32)
    return heights, np.array([xs[0], ys[0]])


def fitted_skin(tops: np.ndarray, origin: np.ndarray, step: float, wall_mm: float) -> np.ndarray:
    """A quadratic surface over the label tops ``[Sx, Sy]`` (NaN: none), lifted so that it
    clears 98 % of them (a stray rib or a bowel loop does not raise it), plus ``wall_mm``."""
    ii, jj = np.nonzero(np.isfinite(tops))
    if len(ii) < 6:
        raise ValueError("too few labelled columns to fit a skin surface")
    x, y = origin[0] + ii * step, origin[1] + jj * step

    def basis(x, y):
        return np.stack([np.ones_like(x), x, y, x * x, x * y, y * y], -1)

    coef, *_ = np.linalg.lstsq(basis(x, y), tops[ii, jj], rcond=None)
    lift = max(float(np.percentile(tops[ii, jj] - basis(x, y) @ coef, 98.0)), 0.0) + wall_mm
    gx, gy = np.meshgrid(origin[0] + step * np.arange(tops.shape[0]), origin[1] + step * np.arange(tops.shape[1]),
                         indexing="ij")
    return (basis(gx, gy) @ coef + lift).astype(np.float32)


def fill_and_smooth(heights: np.ndarray, step: float, sigma_mm: float) -> np.ndarray:
    """NaN columns take their nearest valid neighbour; then a Gaussian of ``sigma_mm``."""
    bad = ~np.isfinite(heights)
    if bad.any():
        idx = ndimage.distance_transform_edt(bad, return_distances=False, return_indices=True)
        heights = heights[tuple(idx)]
    return ndimage.gaussian_filter(heights, sigma_mm / step, mode="nearest").astype(np.float32)


def aorta_sdf_grid(aorta: np.ndarray, voxel_T_patient: np.ndarray, spacing: np.ndarray, step: float,
                   smooth_mm: float, margin_mm: float) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance (mm, < 0 inside) to the aorta on an axis-aligned patient grid.

    Args:
      aorta: ``[I, J, K]`` bool mask in the map's voxels; spacing: ``[3]`` voxel sizes.
      voxel_T_patient: ``[4, 4]``; step: grid step; smooth_mm: blur sigma; margin_mm: outside
        kept around the vessel.
    Returns:
      ``(sdf [X, Y, Z] float32, origin [3])``.
    """
    lo, hi = index_bbox(aorta)
    pad = np.ceil((margin_mm + 3.0 * smooth_mm) / spacing).astype(int) + 1
    lo_c = lo - pad
    crop = np.zeros(tuple(hi - lo + 1 + 2 * pad), np.float32)
    src_lo, src_hi = np.maximum(lo_c, 0), np.minimum(hi + pad, np.array(aorta.shape) - 1)
    crop[tuple(slice(a - c, b - c + 1) for a, b, c in zip(src_lo, src_hi, lo_c))] = aorta[
        tuple(slice(a, b + 1) for a, b in zip(src_lo, src_hi))]
    # Blur the mask in its own voxels (sigma per axis from the anisotropic spacing); the map's
    # outside counts as background, so a vessel cut by the scan's edge ends in a cap there.
    occ_vox = ndimage.gaussian_filter(crop, smooth_mm / spacing, mode="constant", cval=0.0)
    crop_T_patient = voxel_T_patient.copy()
    crop_T_patient[:3, 3] -= lo_c
    # The grid spans the vessel's voxel centres in patient mm (not its oblique index box),
    # widened by half a voxel diagonal and the margin.
    patient_T_voxel = np.linalg.inv(voxel_T_patient)
    ijk = np.argwhere(aorta[tuple(slice(a, b + 1) for a, b in zip(lo, hi))]) + lo
    c = ijk @ patient_T_voxel[:3, :3].T + patient_T_voxel[:3, 3]
    half = 0.5 * float(np.linalg.norm(spacing))
    origin = c.min(0) - half - margin_mm
    shape = np.ceil((c.max(0) + half + margin_mm - origin) / step).astype(int) + 1
    if np.prod(shape) > MAX_SDF_VOXELS:
        raise ValueError(f"aorta sdf grid {tuple(shape)} at {step} mm is too large; raise volunteer.sdf_spacing_mm")
    occ = _sample_grid(occ_vox, crop_T_patient, [origin[i] + step * np.arange(shape[i]) for i in range(3)])
    if occ.max() < 0.5:
        raise ValueError(f"the aorta vanishes when smoothed by {smooth_mm:.2g} mm: it is too small to scan")
    return distance_to_level(occ, step, blur_mm=smooth_mm), origin


def distance_to_level(occ: np.ndarray, step: float, level: float = 0.5, blur_mm: float = 0.0) -> np.ndarray:
    """Signed distance (mm, > 0 where ``occ < level``) of every grid point to the level set
    of a smooth field ``occ [X, Y, Z]`` (grid step ``step`` mm).

    At the grid points next to the level set, a Newton step along the gradient gives the
    sub-voxel offset ``s = (level - occ) / |grad occ|`` and the outward normal
    ``n = -grad occ / |grad occ|``; every other point takes the nearest of those (Euclidean
    feature transform) and ``d(p) = s(q) + (p - q) . n(q)``: exact for a plane, unlike a
    distance transform of the mask, which is off by up to half a step and by a different
    amount at each orientation. A one-step Gaussian then smooths the kinks where the
    nearest point changes.
    """
    inside = occ >= level
    edge = np.zeros_like(inside)
    for ax in range(3):  # points whose 6-neighbourhood crosses the level
        a = [slice(None)] * 3
        b = [slice(None)] * 3
        a[ax], b[ax] = slice(1, None), slice(None, -1)
        cross = inside[tuple(a)] != inside[tuple(b)]
        edge[tuple(a)] |= cross
        edge[tuple(b)] |= cross
    grad = np.gradient(occ, step)
    g = np.stack([gi[edge] for gi in grad], -1)
    gn = np.maximum(np.linalg.norm(g, axis=-1), 1e-6)  # 1e-6 per mm: a flat spot keeps s finite
    s_edge = (level - occ[edge]) / gn
    n_edge = -g / gn[:, None]
    if blur_mm > 0:
        # A Gaussian blur moves the 0.5 level of a curved body inward by sigma^2 H (H: mean
        # curvature, 1/(2r) on a tube of radius r); H = div(n) / 2 of the outward normal field.
        norm = np.maximum(np.sqrt(sum(gi * gi for gi in grad)), 1e-6)
        div = sum(np.gradient(-grad[i] / norm, step, axis=i) for i in range(3))
        s_edge = s_edge - blur_mm**2 * 0.5 * div[edge]
    del grad
    # index of each edge point in the packed arrays, then the nearest edge point of every point
    slot = np.full(occ.shape, -1, np.int64)
    slot[edge] = np.arange(int(edge.sum()))
    near = ndimage.distance_transform_edt(~edge, return_distances=False, return_indices=True)
    sdf = np.empty(occ.shape, np.float32)
    grid = [np.arange(k).reshape([-1 if a == i else 1 for a in range(3)]) for i, k in enumerate(occ.shape)]
    for i0 in range(0, occ.shape[0], 16):  # in x-slabs: bounded memory on large grids
        sl = slice(i0, i0 + 16)
        nq = near[:, sl]
        q = slot[nq[0], nq[1], nq[2]]
        p_minus_q = [(grid[a][sl] if a == 0 else grid[a]) - nq[a] for a in range(3)]  # voxels
        sdf[sl] = s_edge[q] + step * sum(p_minus_q[a] * n_edge[q, a] for a in range(3))
    return ndimage.gaussian_filter(sdf, 1.0, mode="nearest")
