"""Build a :class:`sim.anatomy.labelmap.LabelMapVolunteer` from a NIfTI label map (host side, once).

Steps (all mm):
  1. Read the map and its affine; 2. map labels to tissue classes
     (:mod:`sim.anatomy.labelmap_read`).
  3. Place the anatomy in the patient frame (:mod:`sim.anatomy.phantom`): NIfTI world is RAS+,
     so patient = (-R, S, A) axes, shifted so that the labelled body's centroid is at
     ``x = 0``, the aorta's craniocaudal middle at ``y = 0`` and the skin above that point at
     ``z = 0``.
  4. Skin height map and 5. aorta sdf on a fine grid (:mod:`sim.anatomy.labelmap_fields`);
     the aorta is the largest 26-connected component of its label.
  6. Ground-truth mesh (marching cubes + Taubin), then centreline, diameter profile and
     maximum diameter from the caller's measure of that mesh (:data:`AortaMeasure`).
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from scipy import ndimage

from inrjax.data.masks import largest_component
from inrjax.types import Mesh
from sim.anatomy import labelmap as lm
from sim.anatomy.labelmap_fields import (aorta_sdf_grid, fill_and_smooth, fitted_skin, index_bbox, index_mean,
                                         skin_heights)
from sim.anatomy.labelmap_read import PATIENT_R_RAS, TISSUE_NAMES, read_labelmap, tissue_table
from sim.anatomy.tissue import Tissue

log = logging.getLogger(__name__)

AortaMeasure = Callable[[Mesh], dict]
"""The aorta's measure from its mesh (patient mm): ``measure(mesh) -> {"centreline": [C, 3]
points along it, "s_mm": [C] arc length, "diameters_mm": [C] section diameters (NaN in the
end margins), "max_diameter_mm": float}``, as :func:`inrjax.metrics.diameter.max_diameter`;
raises ``ValueError`` when the mesh is no measurable tube."""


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


def _resample_polyline(points: np.ndarray, n: int) -> np.ndarray:
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))]
    t = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(t, s, points[:, i]) for i in range(3)], -1)



def load_volunteer(cfg: LabelMapConfig, key: jax.Array, measure: AortaMeasure) -> lm.LabelMapVolunteer:
    """Read ``cfg.path`` and build its volunteer (see the module docstring for the steps).

    Args:
      cfg: the map and how to build from it.
      key: draws the echo texture only (the anatomy is the map's).
      measure: the aorta's centreline and diameters from its mesh (:data:`AortaMeasure`;
        the pipeline passes :func:`inrjax.metrics.diameter.max_diameter`, the measure it
        scores with). A ``ValueError`` from it means the aorta is too small to scan.
    Raises:
      ValueError: naming the file: missing aorta label, empty map, no or singular affine, an
        aorta smaller than ``min_diameter_mm`` or shorter than ``min_length_mm``.
    """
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

    labelled = np.isin(labels, aorta_ids)
    aorta = largest_component(labelled)
    if (n_kept := int(aorta.sum())) < (n_all := int(labelled.sum())):
        log.info("label map: aorta has several components; keeping the largest (%d of %d voxels)", n_kept, n_all)
    # Patient frame: RAS axes rotated, then shifted (x: body centroid, y: aorta middle, z: skin).
    patient_T_ras = np.eye(4)
    patient_T_ras[:3, :3] = PATIENT_R_RAS
    patient_T_voxel = patient_T_ras @ ras_T_voxel
    anything = labels > 0
    x0 = (patient_T_voxel[:3, :3] @ index_mean(anything) + patient_T_voxel[:3, 3])[0]
    alo, ahi = index_bbox(aorta)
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
        diam = measure(lm.mesh_from_sdf(sdf[::k, ::k, ::k], sdf_origin, k * cfg.sdf_spacing_mm))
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
