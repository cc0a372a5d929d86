"""Build a :class:`sim.labelmap.LabelMapVolunteer` from a NIfTI label map (host side, once).

Steps (all mm):
  1. Read the map and its affine (nibabel; the sform, else the qform: any orientation,
     spacing, even shear). A map without either, or with a singular one, is refused.
  2. Map labels to tissue classes by a table ``{tissue name: ids}``; unlisted labels are
     generic soft tissue. ``aorta`` is required; ``body`` marks the body outline.
  3. Place the anatomy in the patient frame (:mod:`sim.phantom`): NIfTI world is RAS+, so
     patient = (-R, S, A) axes, shifted so that the labelled body's centroid is at ``x = 0``,
     the aorta's craniocaudal middle at ``y = 0`` and the skin above that point at ``z = 0``.
  4. Skin: the top of the body outline per ``(x, y)`` column (sub-voxel, from the linearly
     interpolated mask), or, without a body label, a quadratic dome fitted over the tops of
     all labelled structures and lifted by ``fitted_wall_mm``; lightly smoothed.
  5. Aorta sdf on a fine axis-aligned grid: the mask (largest component) is blurred
     (Gaussian, ``smooth_mm``) and resampled trilinearly, so its 0.5 level is a sub-voxel
     surface without stair steps; the signed Euclidean distance to that level set is taken
     on the fine grid and smoothed by one grid step.
  6. Ground-truth mesh (marching cubes + Taubin), centreline and maximum diameter
     (:func:`inrjax.metrics.diameter.max_diameter`, the measure the pipeline scores with).
"""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from scipy import ndimage

from sim import labelmap as lm
from sim.phantom import Tissue

log = logging.getLogger(__name__)

# Tissue names of the label table (``aorta`` becomes the sdf; ``body`` is soft tissue that
# also gives the skin outline).
TISSUE_NAMES = {
    "aorta": Tissue.VISCERA, "body": Tissue.VISCERA, "viscera": Tissue.VISCERA, "skin": Tissue.SKIN,
    "fat": Tissue.FAT, "muscle": Tissue.MUSCLE, "ivc": Tissue.IVC, "bone": Tissue.BONE,
    "disc": Tissue.DISC, "gas": Tissue.GAS,
}

# NIfTI world (RAS+: x to the patient's right, y anterior, z superior) -> patient frame
# (x to the patient's left, y head, z anterior). Proper rotation (det +1).
PATIENT_R_RAS = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])

# Largest fine sdf grid accepted (voxels; 4 bytes each on the host and the device).
MAX_SDF_VOXELS = 200_000_000


@dataclasses.dataclass(frozen=True)
class LabelMapConfig:
    """How a label map becomes a volunteer (mm unless noted).

    Attributes:
      path: the NIfTI file (``.nii`` / ``.nii.gz``).
      labels: ``{tissue name: id | [ids] | "a-b" ranges}``, names from :data:`TISSUE_NAMES`.
      sdf_spacing_mm: step of the fine aorta sdf grid.
      smooth_mm: Gaussian sigma on the aorta mask before resampling; ``None``: half the
        map's largest voxel spacing (enough to average the stair steps, shrinks a 10 mm
        radius by under 0.05 mm).
      margin_mm: outside kept around the aorta in the sdf grid.
      skin_spacing_mm, skin_smooth_mm: skin height-map step and Gaussian sigma.
      fitted_wall_mm: without a body label, the fitted skin's height above the labels.
      wall_mm: aorta wall thickness; layers_mm: (skin, fat, muscle) over generic tissue.
      min_diameter_mm, min_length_mm: smallest aorta (max diameter, centreline) to scan.
      n_nodes: centreline nodes kept; n_texture, texture_amp: echo texture.
    """

    path: str
    labels: dict = dataclasses.field(default_factory=lambda: {"aorta": 1})
    sdf_spacing_mm: float = 0.5
    smooth_mm: float | None = None
    margin_mm: float = 10.0
    skin_spacing_mm: float = 2.0
    skin_smooth_mm: float = 3.0
    fitted_wall_mm: float = 25.0
    wall_mm: float = 2.0
    layers_mm: tuple[float, float, float] = (2.0, 14.0, 10.0)
    min_diameter_mm: float = 8.0
    min_length_mm: float = 30.0
    n_nodes: int = 64
    n_texture: int = 6
    texture_amp: tuple[float, float] = (0.2, 0.35)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "LabelMapConfig":
        """From the plain keys of ``configs/volunteer/from_labelmap.yaml`` (name, seed, kind
        and breathing belong to the caller)."""
        d = {k: v for k, v in d.items() if k not in ("name", "seed", "kind", "breathing")}
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"volunteer (label map): unknown keys {unknown}; known: {sorted(names)}")
        if not d.get("path"):
            raise ValueError("volunteer.path (a NIfTI label map, .nii or .nii.gz) is required for a label-map volunteer")
        for k in ("layers_mm", "texture_amp"):
            if k in d:
                d[k] = tuple(float(v) for v in d[k])
        return cls(**{**d, "path": str(d["path"]), "labels": dict(d.get("labels") or {})})


# ----------------------------------------------------------------------------- reading


def read_labelmap(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """``(labels [I, J, K] int32, ras_T_voxel [4, 4] float64)`` of a NIfTI label map.

    Raises:
      FileNotFoundError: no such file.
      ValueError: not NIfTI, not 3D, non-integer or negative labels, no affine (sform and
        qform codes both 0), a singular or non-finite affine, or every voxel 0.
    """
    import nibabel as nib

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: label map not found")
    try:
        img = nib.load(str(path))
    except Exception as e:  # nibabel raises several types for unreadable files
        raise ValueError(f"{path}: not a readable NIfTI label map ({e})") from e
    if not isinstance(img, (nib.Nifti1Image, nib.Nifti2Image)):
        raise ValueError(f"{path}: not a NIfTI image ({type(img).__name__}); write the label map as .nii or .nii.gz")
    sform, s_code = img.header.get_sform(coded=True)
    qform, q_code = img.header.get_qform(coded=True)
    affine = sform if s_code > 0 else qform if q_code > 0 else None
    if affine is None:
        raise ValueError(f"{path}: the label map has no affine (sform_code and qform_code are 0), so its voxels "
                         "cannot be placed in mm; save it with the affine of its CT")
    affine = np.asarray(affine, np.float64)
    det = np.linalg.det(affine[:3, :3]) if np.isfinite(affine).all() else 0.0
    if abs(det) < 1e-6:  # mm^3 per voxel: a real map has ~0.1-10
        raise ValueError(f"{path}: the label map's affine is singular or not finite (det = {det:.3g}):\n{affine}")
    data = np.asanyarray(img.dataobj)
    while data.ndim > 3 and data.shape[-1] == 1:
        data = data[..., 0]
    if data.ndim != 3:
        raise ValueError(f"{path}: expected a 3D label map, got shape {data.shape}")
    if np.issubdtype(data.dtype, np.floating):
        if not np.all(np.isfinite(data)) or not np.array_equal(data, np.round(data)):
            raise ValueError(f"{path}: labels must be integers, got non-integer {data.dtype} values")
    data = np.asarray(data, np.int32)
    if not data.any():
        raise ValueError(f"{path}: the label map is empty (every voxel is 0)")
    if data.min() < 0:
        raise ValueError(f"{path}: labels must be >= 0, found {data.min()}")
    return data, affine


def parse_ids(value, what: str) -> list[int]:
    """Label ids from ``id``, ``[ids]``, ``"a-b"`` (inclusive) or a list mixing them."""
    if value is None:
        return []
    items = value if isinstance(value, (list, tuple)) else [value]
    out: list[int] = []
    for v in items:
        if isinstance(v, str) and "-" in v.strip()[1:]:
            a, b = v.split("-", 1)
            out.extend(range(int(a), int(b) + 1))
        else:
            try:
                out.append(int(v))
            except (TypeError, ValueError):
                raise ValueError(f"volunteer.labels.{what}: {v!r} is not a label id or an 'a-b' range") from None
    return out


def tissue_table(labels: dict[str, Any]) -> dict[str, list[int]]:
    """``{tissue name: [ids]}`` checked: known names, ``aorta`` present, no id twice."""
    unknown = sorted(set(labels) - set(TISSUE_NAMES))
    if unknown:
        raise ValueError(f"volunteer.labels: unknown tissue names {unknown}; known: {sorted(TISSUE_NAMES)}")
    table = {k: parse_ids(v, k) for k, v in labels.items()}
    if not table.get("aorta"):
        raise ValueError("volunteer.labels.aorta: the aorta's label id(s) are required")
    seen: dict[int, str] = {}
    for name, ids in table.items():
        for i in ids:
            if i in seen and seen[i] != name:
                raise ValueError(f"volunteer.labels: label {i} is listed under both {seen[i]!r} and {name!r}")
            seen[i] = name
    return table


# ----------------------------------------------------------------------------- fields


def _voxel_corners(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``[8, 3]`` corners of the index box ``[lo, hi]`` widened by half a voxel."""
    c = np.array(np.meshgrid(*[[a - 0.5, b + 0.5] for a, b in zip(lo, hi)], indexing="ij"))
    return c.reshape(3, -1).T


def _index_bbox(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inclusive index bounds ``(lo [3], hi [3])`` of a non-empty mask."""
    lo, hi = [], []
    for ax in range(3):
        hit = np.flatnonzero(mask.any(axis=tuple(a for a in range(3) if a != ax)))
        lo.append(hit[0])
        hi.append(hit[-1])
    return np.array(lo), np.array(hi)


def _index_mean(mask: np.ndarray) -> np.ndarray:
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
    lo, hi = _index_bbox(body)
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


def largest_component(mask: np.ndarray) -> np.ndarray:
    """The largest 26-connected component of a non-empty boolean mask (labelled within its
    bounding box: a whole CT's worth of int32 labels would cost gigabytes)."""
    lo, hi = _index_bbox(mask)
    box = tuple(slice(a, b + 1) for a, b in zip(lo, hi))
    lab, n = ndimage.label(mask[box], structure=np.ones((3, 3, 3)))
    if n <= 1:
        return mask
    sizes = np.bincount(lab.ravel())[1:]
    log.info("label map: aorta has %d components; keeping the largest (%d of %d voxels)", n, sizes.max(), sizes.sum())
    out = np.zeros_like(mask)
    out[box] = lab == (1 + int(np.argmax(sizes)))
    return out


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
    lo, hi = _index_bbox(aorta)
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


def _resample_polyline(points: np.ndarray, n: int) -> np.ndarray:
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))]
    t = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(t, s, points[:, i]) for i in range(3)], -1)


# ----------------------------------------------------------------------------- volunteer


def load_volunteer(cfg: LabelMapConfig, key: jax.Array) -> lm.LabelMapVolunteer:
    """Read ``cfg.path`` and build its volunteer (see the module docstring for the steps).

    ``key`` draws the echo texture only (the anatomy is the map's). Raises ``ValueError``
    naming the file: missing aorta label, empty map, no or singular affine, an aorta smaller
    than ``min_diameter_mm`` or shorter than ``min_length_mm``.
    """
    from inrjax.metrics.diameter import max_diameter

    path = Path(cfg.path)
    table = tissue_table(cfg.labels)
    labels, ras_T_voxel = read_labelmap(path)
    present = np.flatnonzero(np.bincount(labels.ravel()))
    aorta_ids = table["aorta"]
    if not np.isin(aorta_ids, present).any():
        raise ValueError(f"{path}: aorta label {aorta_ids if len(aorta_ids) > 1 else aorta_ids[0]} is not in the "
                         f"label map (labels present: {present[present > 0].tolist()[:40]}); "
                         "set volunteer.labels.aorta")
    lut = np.full(int(labels.max()) + 1, Tissue.VISCERA, np.uint8)
    for name, ids in table.items():
        ids = [i for i in ids if i < len(lut)]
        lut[ids] = TISSUE_NAMES[name]
    spacing = np.linalg.norm(ras_T_voxel[:3, :3], axis=0)
    smooth_mm = float(cfg.smooth_mm) if cfg.smooth_mm is not None else float(spacing.max())

    aorta = largest_component(np.isin(labels, aorta_ids))
    # Patient frame: RAS axes rotated, then shifted (x: body centroid, y: aorta middle, z: skin).
    patient_T_ras = np.eye(4)
    patient_T_ras[:3, :3] = PATIENT_R_RAS
    patient_T_voxel = patient_T_ras @ ras_T_voxel
    anything = labels > 0
    x0 = (patient_T_voxel[:3, :3] @ _index_mean(anything) + patient_T_voxel[:3, 3])[0]
    alo, ahi = _index_bbox(aorta)
    sub = np.argwhere(aorta[tuple(slice(a, b + 1) for a, b in zip(alo, ahi))]) + alo
    y_a = sub @ patient_T_voxel[1, :3] + patient_T_voxel[1, 3]
    patient_T_ras[:3, 3] = [-x0, -0.5 * (y_a.min() + y_a.max()), 0.0]
    patient_T_voxel = patient_T_ras @ ras_T_voxel
    voxel_T_patient = np.linalg.inv(patient_T_voxel)
    extent = np.ptp(sub @ patient_T_voxel[:3, :3].T, axis=0)
    if extent.max() < cfg.min_length_mm:
        raise ValueError(f"{path}: the aorta (label {aorta_ids}) spans {extent.max():.1f} mm, shorter than "
                         f"min_length_mm = {cfg.min_length_mm} mm: too small to scan")

    body_ids = [i for i in table.get("body", []) if i in present]
    step_z = float(spacing.min())  # the crossing is interpolated between samples
    tops, skin_origin = skin_heights(anything, voxel_T_patient, cfg.skin_spacing_mm, step_z)
    if not body_ids:  # no body outline in the map: a smooth dome over what is labelled
        try:
            tops = fitted_skin(tops, skin_origin, cfg.skin_spacing_mm, cfg.fitted_wall_mm)
        except ValueError as e:
            raise ValueError(f"{path}: {e}") from e
    skin = fill_and_smooth(tops, cfg.skin_spacing_mm, cfg.skin_smooth_mm)
    u = -skin_origin / cfg.skin_spacing_mm
    z0 = float(ndimage.map_coordinates(skin, u[:, None], order=1, mode="nearest")[0])
    patient_T_ras[2, 3] = -z0
    skin = skin - z0
    patient_T_voxel = patient_T_ras @ ras_T_voxel
    voxel_T_patient = np.linalg.inv(patient_T_voxel)

    try:
        sdf, sdf_origin = aorta_sdf_grid(aorta, voxel_T_patient, spacing, cfg.sdf_spacing_mm, smooth_mm,
                                         cfg.margin_mm)
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from e
    try:
        # Diameter and centreline on a grid of about 1 mm (as accurate here, 4-8x fewer sections' edges).
        k = max(1, int(round(1.0 / cfg.sdf_spacing_mm)))
        diam = max_diameter(lm.mesh_from_sdf(sdf[::k, ::k, ::k], sdf_origin, k * cfg.sdf_spacing_mm))
    except ValueError as e:
        raise ValueError(f"{path}: the aorta (label {aorta_ids}) is too small to scan: {e}") from e
    cl, d = diam["centreline"], diam["diameters_mm"]
    length = float(diam["s_mm"][-1])
    if diam["max_diameter_mm"] < cfg.min_diameter_mm or length < cfg.min_length_mm:
        raise ValueError(f"{path}: the aorta (label {aorta_ids}) is too small to scan: max diameter "
                         f"{diam['max_diameter_mm']:.1f} mm (min_diameter_mm = {cfg.min_diameter_mm}), centreline "
                         f"{length:.1f} mm (min_length_mm = {cfg.min_length_mm})")
    ok = np.isfinite(d)  # NaN in the end margins: those nodes take the nearest measured section
    d = np.interp(np.arange(len(d)), np.flatnonzero(ok), d[ok])
    if cl[0, 1] < cl[-1, 1]:  # cranial (+y) first, as the parametric volunteer
        cl, d = cl[::-1], d[::-1]
    nodes = _resample_polyline(cl, cfg.n_nodes)
    s_cl = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(cl, axis=0), axis=1))]
    radius = 0.5 * np.interp(np.linspace(0.0, s_cl[-1], cfg.n_nodes), s_cl, d)

    tex_freq, tex_phase, tex_amp = lm.sample_texture(key, cfg.n_texture, cfg.texture_amp)
    f32 = lambda a: jnp.asarray(np.asarray(a, np.float32))  # noqa: E731
    return lm.LabelMapVolunteer(
        tissue=jnp.asarray(lut[labels]), voxel_T_patient=f32(voxel_T_patient), patient_T_ras=f32(patient_T_ras),
        sdf=f32(sdf), sdf_origin=f32(sdf_origin), sdf_spacing=f32(cfg.sdf_spacing_mm), skin=f32(skin),
        skin_origin=f32(skin_origin), skin_spacing=f32(cfg.skin_spacing_mm), aorta_nodes=f32(nodes),
        aorta_radius=f32(radius), max_diameter_mm=f32(diam["max_diameter_mm"]), wall_mm=f32(cfg.wall_mm),
        layers=f32(cfg.layers_mm), tex_freq=f32(tex_freq), tex_phase=f32(tex_phase), texture_amp=f32(tex_amp),
    )
