"""Analytic sweeps for tests and the default job: a tube (the aorta) of known
radius along a known centreline, scanned transversally by a convex probe.

World frame ``W``: ``x`` lateral (patient's left), ``y`` craniocaudal (the sweep
direction), ``z`` anteroposterior, up (anterior); the skin is the plane ``z = 0``.
The probe looks down (-z) and its image plane is the transverse plane ``y = const``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from inrjax.data import calibration, pose_chain
from inrjax.types import ProbeGeometry, Sweep

# Probe looking straight down: P x -> W x, P z -> W -z, P y -> W -y (det +1).
R_W_P_DOWN = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])


@dataclasses.dataclass(frozen=True)
class TubePhantom:
    """A tube of radius ``radius_mm`` around ``c(y) = (x0 + a sin(2 pi y / lam), y, z0)``.

    Intensity: dark lumen, textured tissue, a bright wall, smooth over ``edge_mm``.
    """

    radius_mm: float = 10.0
    depth_mm: float = 45.0
    sway_mm: float = 4.0
    sway_wavelength_mm: float = 160.0
    edge_mm: float = 0.6
    lumen: float = 0.12
    tissue: float = 0.5
    wall: float = 0.85

    def centre(self, y: np.ndarray) -> np.ndarray:
        """``[..., 3]`` centreline points at craniocaudal positions ``y [...]``, mm."""
        y = np.asarray(y, np.float64)
        x = self.sway_mm * np.sin(2 * np.pi * y / self.sway_wavelength_mm)
        return np.stack([x, y, np.full_like(y, -self.depth_mm)], -1)

    def signed_distance(self, p: np.ndarray) -> np.ndarray:
        """Approximate signed distance ``[...]`` (mm, < 0 inside) measured in the transverse
        plane; exact for the straight tube, within a fraction of a mm for the gentle sway."""
        c = self.centre(p[..., 1])
        return np.hypot(p[..., 0] - c[..., 0], p[..., 2] - c[..., 2]) - self.radius_mm

    def label(self, p: np.ndarray) -> np.ndarray:
        return (self.signed_distance(p) < 0).astype(np.int32)

    def intensity(self, p: np.ndarray) -> np.ndarray:
        """Intensity in [0, 1] at world points ``p [..., 3]`` mm."""
        sd = self.signed_distance(p)
        x, y, z = p[..., 0], p[..., 1], p[..., 2]
        texture = self.tissue + 0.15 * np.sin(x / 9.0) * np.cos(z / 11.0 + y / 23.0)
        inside = 1.0 / (1.0 + np.exp(sd / (0.5 * self.edge_mm)))
        wall = np.exp(-0.5 * ((sd - 0.8) / 1.0) ** 2)
        val = inside * self.lumen + (1 - inside) * texture
        return np.clip(val + (self.wall - val) * wall * (1 - inside), 0.0, 1.0)


def default_geometry(width_px: int = 64, height_px: int = 64) -> ProbeGeometry:
    """A small convex probe: 70 mm depth, 40 mm radius, 60 degree opening."""
    return ProbeGeometry(
        kind="convex", width_px=width_px, height_px=height_px, depth_mm=70.0,
        opening_angle_rad=np.deg2rad(60.0), radius_mm=40.0,
    )


def breathing_offset_mm(t_s: np.ndarray, amplitude_mm: float, period_s: float = 4.0, n: int = 2) -> np.ndarray:
    """Lujan-form AP displacement ``b (1 - cos^(2n)(pi t / tau))``, 0 at exhale, ``b`` at inhale."""
    return amplitude_mm * (1.0 - np.cos(np.pi * np.asarray(t_s) / period_s) ** (2 * n))


def frame_world_points(W_T_I: np.ndarray, height_px: int, width_px: int) -> np.ndarray:
    """World positions ``[N, H, W, 3]`` (mm) of every pixel centre of every frame."""
    u, v = np.meshgrid(np.arange(width_px), np.arange(height_px))
    uv1 = np.stack([u, v, np.zeros_like(u), np.ones_like(u)], -1).astype(np.float64)
    return np.einsum("nij,hwj->nhwi", W_T_I, uv1)[..., :3]


def tube_sweep(
    num_frames: int = 48,
    length_mm: float = 96.0,
    geometry: ProbeGeometry | None = None,
    phantom: TubePhantom | None = None,
    frame_rate_hz: float = 10.0,
    breathing_mm: float = 0.0,
    breathing_period_s: float = 4.0,
    start_y_mm: float = 0.0,
    motion_w: tuple[float, float, float] = (0.0, 0.0, 1.0),
) -> tuple[Sweep, TubePhantom]:
    """Sweep a convex probe along the tube, centred on it, one transverse frame per step.

    With ``breathing_mm > 0`` the anatomy moves up (+z) by the Lujan offset while the
    recorded probe poses stay rigid, as a rigid tracker with a fixed probe would see.
    The skin (and ``trajectory``) rises by the offset ``d(t)`` along +z; the tube moves by
    ``d(t) * motion_w`` (default: with the skin), as the simulator's anatomy moves by
    ``d(t) * (0, -cc_per_ap, ap_fraction)``.

    Returns:
      ``(sweep, phantom)``: frames ``[N, H, W]`` in [0, 1], labels (1 = aorta), and the truth.
    """
    geometry = geometry or default_geometry()
    phantom = phantom or TubePhantom()
    y = start_y_mm + np.linspace(0.0, length_mm, num_frames)
    t = np.arange(num_frames) / frame_rate_hz
    tip = phantom.centre(y)
    tip[:, 2] = 0.0  # on the skin
    W_T_P = pose_chain.rigid(np.broadcast_to(R_W_P_DOWN, (num_frames, 3, 3)), tip)
    P_T_I = calibration.probe_T_image(geometry)
    W_T_I = W_T_P @ P_T_I
    pts = frame_world_points(W_T_I, geometry.height_px, geometry.width_px)
    offset = breathing_offset_mm(t, breathing_mm, breathing_period_s)
    pts_anatomy = pts - np.asarray(motion_w, np.float64) * offset[:, None, None, None]
    fan = calibration.fan_mask(geometry)
    frames = (phantom.intensity(pts_anatomy) * fan).astype(np.float32)
    labels = (phantom.label(pts_anatomy) * fan).astype(np.int32)
    sweep = Sweep(
        frames=frames, labels=labels, W_T_I=W_T_I, P_T_I=P_T_I, timestamps=t,
        valid=np.ones(num_frames, bool), geometry=geometry, num_classes=2,
        trajectory=tip + np.array([0.0, 0.0, 1.0]) * offset[:, None],
        metadata={"source": "synthetic.tube", "radius_mm": phantom.radius_mm},
    )
    return sweep, phantom
