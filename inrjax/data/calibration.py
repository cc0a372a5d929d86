"""Image-to-probe calibration ``P_T_I`` (pixels to mm), paper eq. 2.

Probe frame ``P``: origin at the centre of the transducer face (where it touches
the skin), ``z`` along the probe axis into the body (depth), ``x`` along the image
columns (lateral), ``y = z x x`` the elevation (out of the image plane).

Image frame ``I``: homogeneous pixel coordinates ``(u, v, w, 1)`` with ``u`` the
column (0 .. W-1), ``v`` the row (0 at the top, nearest the probe), ``w`` the
out-of-plane offset in mm (0 for pixels). Pixel *centres* sit at integer indices,
as in PLUS and ITK.

Convex probe (paper eq. 2): with depth d, probe radius r and opening angle theta,
R = d + r, w = 2 R sin(theta/2), h = r - r cos(theta/2). The scan-converted
image is the bounding box of the fan: ``w`` mm wide, from ``z = -h`` (the fan's
upper corners, behind the face's centre) to ``z = d``, so its height is d + h.
The fan apex (centre of curvature) is at ``z = -r`` on the axis.
"""

from __future__ import annotations

import numpy as np

from inrjax.types import ProbeGeometry


def convex_extent_mm(geom: ProbeGeometry) -> tuple[float, float]:
    """Return ``(w, h)`` of paper eq. 2 in mm: image width and fan-corner rise."""
    R = geom.depth_mm + geom.radius_mm
    half = geom.opening_angle_rad / 2.0
    return 2.0 * R * np.sin(half), geom.radius_mm - geom.radius_mm * np.cos(half)


def image_extent_mm(geom: ProbeGeometry) -> tuple[float, float, float]:
    """``(width_mm, z_top_mm, z_bottom_mm)`` of the image rectangle in the probe frame."""
    if geom.kind == "convex":
        w, h = convex_extent_mm(geom)
        return w, -h, geom.depth_mm
    return geom.width_mm, 0.0, geom.depth_mm


def pixel_spacing_mm(geom: ProbeGeometry) -> tuple[float, float]:
    """``(sx, sz)``: mm per column and mm per row."""
    width, z0, z1 = image_extent_mm(geom)
    return width / (geom.width_px - 1), (z1 - z0) / (geom.height_px - 1)


def probe_T_image(geom: ProbeGeometry) -> np.ndarray:
    """``P_T_I`` ``[4, 4]`` float64: pixel ``(u, v, w, 1)`` -> probe mm.

    Column ``(W-1)/2`` lies on the probe axis, row 0 at the image top
    (``z = -h`` convex, ``0`` linear), row ``H-1`` at depth ``d``. The out-of-plane
    coordinate ``w`` maps to ``-y`` so that the linear part has positive determinant.
    """
    sx, sz = pixel_spacing_mm(geom)
    _, z0, _ = image_extent_mm(geom)
    T = np.zeros((4, 4))
    T[0, 0] = sx
    T[0, 3] = -sx * (geom.width_px - 1) / 2.0
    T[2, 1] = sz
    T[2, 3] = z0
    T[1, 2] = -1.0
    T[3, 3] = 1.0
    return T


def fan_mask(geom: ProbeGeometry) -> np.ndarray:
    """``[H, W]`` bool: pixels inside the imaged sector (all True for a linear probe)."""
    if geom.kind == "linear":
        return np.ones((geom.height_px, geom.width_px), bool)
    u, v = np.meshgrid(np.arange(geom.width_px), np.arange(geom.height_px))
    pts = pixels_to_probe(geom, np.stack([u, v], -1).reshape(-1, 2)).reshape(
        geom.height_px, geom.width_px, 3
    )
    x, z = pts[..., 0], pts[..., 2] + geom.radius_mm  # relative to the apex
    rho = np.hypot(x, z)
    phi = np.arctan2(x, z)
    # Half-pixel slack so the sector's edge pixels (whose centres lie on the arc) stay in.
    sx, sz = pixel_spacing_mm(geom)
    slack = 0.5 * max(sx, sz)
    inside_r = (rho >= geom.radius_mm - slack) & (rho <= geom.radius_mm + geom.depth_mm + slack)
    inside_phi = np.abs(phi) <= geom.opening_angle_rad / 2.0 + slack / (geom.radius_mm + geom.depth_mm)
    return inside_r & inside_phi


def data_mask(sweep) -> np.ndarray:
    """``[H, W]`` bool: the pixels of ``sweep``'s frames that carry data, its own ``pixel_mask`` (a PLUS
    fan and clip rectangle) or else its probe's :func:`fan_mask`."""
    return fan_mask(sweep.geometry) if sweep.pixel_mask is None else np.asarray(sweep.pixel_mask, bool)


def pixels_to_probe(geom_or_T, uv: np.ndarray) -> np.ndarray:
    """Map pixel coordinates ``uv [..., 2]`` to probe-frame mm ``[..., 3]``.

    ``geom_or_T`` is a :class:`ProbeGeometry` or a ``P_T_I`` matrix.
    """
    T = probe_T_image(geom_or_T) if isinstance(geom_or_T, ProbeGeometry) else np.asarray(geom_or_T)
    uv = np.asarray(uv, np.float64)
    return uv[..., 0:1] * T[:3, 0] + uv[..., 1:2] * T[:3, 1] + T[:3, 3]


def probe_to_pixels(geom_or_T, p: np.ndarray) -> np.ndarray:
    """Inverse of :func:`pixels_to_probe` for in-plane points: mm ``[..., 3]`` -> ``(u, v, w)``."""
    T = probe_T_image(geom_or_T) if isinstance(geom_or_T, ProbeGeometry) else np.asarray(geom_or_T)
    Tinv = np.linalg.inv(T)
    p = np.asarray(p, np.float64)
    return p @ Tinv[:3, :3].T + Tinv[:3, 3]
