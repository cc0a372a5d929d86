"""The probe YAML of a frame folder (``data=frames``): the probe's geometry and the poses' convention.

A probe file::

    probe:
      kind: linear            # linear: width_mm, depth_mm; convex: radius_mm, opening_angle_deg, depth_mm
      width_mm: 80.0
      depth_mm: 140.0
    poses:
      maps: probe_to_world    # or world_to_probe (the file holds inverses)
      units: mm               # mm or m (translations)
      layout: row_major       # a .txt/.csv row or .npy matrix as written (row_major) or transposed
      lateral_axis: x         # the pose frame's axis along the image columns (+u): x, y, z, -x, -y, -z
      depth_axis: y           # its axis down the rows (+v, away from the transducer)
      origin_px: [128, 0]     # linear: (column, row) of the pixel at the pose frame's origin
      orthonormal_tol: 1e-4   # rotations off SO(3) by up to this are projected onto it; more is refused
    frame_rate_hz: 10.0       # timestamps where the folder has none

Pixel spacing of a linear probe is its pitch, ``width_mm / W`` and ``depth_mm / H`` (a pixel covers
that much of the aperture). A convex probe's pose frame has its origin at the centre of the transducer
face, as the paper's eq. 2 (:mod:`inrjax.data.calibration`).
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from inrjax.data import calibration
from inrjax.types import ProbeGeometry, SweepError

SHIPPED = Path(__file__).parent / "probes"  # probe files shipped with inrjax, by name
_AXES = {"x": 0, "y": 1, "z": 2}


@dataclasses.dataclass(frozen=True)
class ProbeFile:
    """A probe file, read.

    Attributes:
      path: the file.
      kind: ``linear`` or ``convex``.
      width_mm, depth_mm: linear aperture and depth, mm; convex depth below the face, mm.
      radius_mm, opening_angle_deg: convex transducer radius (mm) and fan opening (degrees).
      maps: ``probe_to_world`` or ``world_to_probe``.
      units: ``mm`` or ``m``.
      layout: ``row_major`` or ``column_major``.
      lateral_axis, depth_axis: the pose frame's axes along columns and rows (``x``, ``-z``, ...).
      origin_px: linear probes, ``(column, row)`` of the pose frame's origin; None: top row's centre.
      orthonormal_tol: the largest ``|R^T R - I|`` projected onto a rotation rather than refused.
      frame_rate_hz: the frame rate assumed where the folder holds no timestamps, Hz.
    """

    path: Path
    kind: str
    depth_mm: float
    width_mm: float = 0.0
    radius_mm: float = 0.0
    opening_angle_deg: float = 0.0
    maps: str = "probe_to_world"
    units: str = "mm"
    layout: str = "row_major"
    lateral_axis: str = "x"
    depth_axis: str = "z"
    origin_px: tuple[float, float] | None = None
    orthonormal_tol: float = 1e-4
    frame_rate_hz: float = 10.0

    def geometry(self, height_px: int, width_px: int) -> ProbeGeometry:
        """The :class:`ProbeGeometry` of ``H x W`` frames (a linear one with the pitch spacing)."""
        if self.kind == "convex":
            return ProbeGeometry("convex", width_px, height_px, self.depth_mm,
                                 opening_angle_rad=float(np.deg2rad(self.opening_angle_deg)), radius_mm=self.radius_mm)
        sx, sz = self.width_mm / width_px, self.depth_mm / height_px
        return ProbeGeometry("linear", width_px, height_px, sz * (height_px - 1), width_mm=sx * (width_px - 1))

    def pose_T_image(self, height_px: int, width_px: int) -> np.ndarray:
        """``[4, 4]``: pixel ``(u, v, w, 1)`` -> the pose frame, mm (``w``: out of plane)."""
        geom = self.geometry(height_px, width_px)
        P_T_I = calibration.probe_T_image(geom)  # inrjax's probe frame: x lateral, z depth
        if self.kind == "linear":
            c, r = self.origin_px if self.origin_px is not None else ((width_px - 1) / 2.0, 0.0)
            sx, sz = P_T_I[0, 0], P_T_I[2, 1]
            P_T_I[0, 3], P_T_I[2, 3] = -sx * c, -sz * r
        lat, dep = axis_vector(self.lateral_axis), axis_vector(self.depth_axis)
        U_T_P = np.eye(4)
        U_T_P[:3, :3] = np.stack([lat, np.cross(dep, lat), dep], 1)  # P's x, y = z cross x, z
        return U_T_P @ P_T_I


def axis_vector(name: str) -> np.ndarray:
    """``[3]`` unit vector of an axis name ``x``, ``y``, ``z`` with an optional ``-``."""
    sign = -1.0 if name.startswith("-") else 1.0
    e = np.zeros(3)
    e[_AXES[name.lstrip("-+")]] = sign
    return e


def _need(section: dict[str, Any], key: str, path: Path, where: str) -> Any:
    if key not in section:
        raise SweepError(f"{path}: {where}.{key} is missing")
    return section[key]


def read_probe_file(path: str | os.PathLike) -> ProbeFile:
    """Read a probe YAML (a path, or the name of a shipped one such as ``ultranerf_synthetic``).

    Raises:
      SweepError: the file is missing or not YAML, a field is missing, unknown or out of range;
        the message names the file and the field.
    """
    path = Path(path)
    if not path.exists() and (SHIPPED / f"{path}.yaml").exists():
        path = SHIPPED / f"{path}.yaml"
    if not path.is_file():
        raise SweepError(f"{path}: no such probe file (shipped ones: "
                         f"{', '.join(sorted(p.stem for p in SHIPPED.glob('*.yaml')))})")
    try:
        doc = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise SweepError(f"{path}: not valid YAML ({e})") from e
    if not isinstance(doc, dict):
        raise SweepError(f"{path}: expected a mapping with 'probe' and 'poses'")
    unknown = sorted(set(doc) - {"probe", "poses", "frame_rate_hz"})
    if unknown:
        raise SweepError(f"{path}: unknown key {unknown[0]!r} (known: probe, poses, frame_rate_hz)")
    probe = dict(_need(doc, "probe", path, "file") or {})
    poses = dict(_need(doc, "poses", path, "file") or {})
    kind = _need(probe, "kind", path, "probe")
    shape_keys = {"linear": ("width_mm", "depth_mm"), "convex": ("radius_mm", "opening_angle_deg", "depth_mm")}
    if kind not in shape_keys:
        raise SweepError(f"{path}: probe.kind is {kind!r}, expected linear or convex")
    fields: dict[str, Any] = {"path": path, "kind": kind}
    for key in shape_keys[kind]:
        fields[key] = float(_need(probe, key, path, "probe"))
    extra = sorted(set(probe) - {"kind", *shape_keys[kind]})
    if extra:
        raise SweepError(f"{path}: probe.{extra[0]} does not apply to a {kind} probe")
    choices = {"maps": ("probe_to_world", "world_to_probe"), "units": ("mm", "m"),
               "layout": ("row_major", "column_major")}
    for key, allowed in choices.items():
        value = _need(poses, key, path, "poses")
        if value not in allowed:
            raise SweepError(f"{path}: poses.{key} is {value!r}, expected one of {', '.join(allowed)}")
        fields[key] = value
    for key in ("lateral_axis", "depth_axis"):
        value = str(_need(poses, key, path, "poses"))
        if value.lstrip("-+") not in _AXES:
            raise SweepError(f"{path}: poses.{key} is {value!r}, expected x, y, z or -x, -y, -z")
        fields[key] = value
    if abs(axis_vector(fields["lateral_axis"]) @ axis_vector(fields["depth_axis"])) > 0:
        raise SweepError(f"{path}: poses.lateral_axis and poses.depth_axis must be different axes")
    if "origin_px" in poses:
        if kind != "linear":
            raise SweepError(f"{path}: poses.origin_px applies to a linear probe only (a convex one's origin is "
                             "the centre of its face)")
        origin = poses["origin_px"]
        if not (isinstance(origin, (list, tuple)) and len(origin) == 2):
            raise SweepError(f"{path}: poses.origin_px must be [column, row], got {origin!r}")
        fields["origin_px"] = (float(origin[0]), float(origin[1]))
    unknown = sorted(set(poses) - {*choices, "lateral_axis", "depth_axis", "origin_px", "orthonormal_tol"})
    if unknown:
        raise SweepError(f"{path}: unknown key poses.{unknown[0]}")
    fields["orthonormal_tol"] = float(poses.get("orthonormal_tol", ProbeFile.orthonormal_tol))
    fields["frame_rate_hz"] = float(doc.get("frame_rate_hz", ProbeFile.frame_rate_hz))
    for key in ("depth_mm", "width_mm", "radius_mm", "frame_rate_hz"):
        if key in fields and not fields[key] > 0:
            raise SweepError(f"{path}: {key} must be > 0, got {fields[key]}")
    if kind == "convex" and not 0 < fields["opening_angle_deg"] < 180:
        raise SweepError(f"{path}: probe.opening_angle_deg must be in (0, 180), got {fields['opening_angle_deg']}")
    return ProbeFile(**fields)
