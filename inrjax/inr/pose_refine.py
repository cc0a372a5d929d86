"""Per-frame SE(3) pose refinement (``inr.pose_refine``), learned with the field (issue 35).

A tracked frame's pose is off by the tracking system's errors (hand-eye calibration, joint
noise, latency: ``sim/world/tracking.py``). Each frame ``i`` gets a correction
``xi_i = (rho_i, v_i)`` on the Lie algebra se(3), applied in the world frame about the frame's
own centre ``c_i`` (the image centre's world point, mm), so that rotation and translation stay
nearly decoupled:

    p' = c_i + R_i (p - c_i) + t_i  =  p + (R_i - I)(p - c_i) + t_i,      (R_i, t_i) = exp(xi_i),   omega_i = rho_i / radius_mm,

with ``rho_i`` the rotation vector expressed as mm of arc at ``radius_mm`` (so one learning
rate suits both parts; 50 mm is about the aorta's depth) and ``v_i`` mm. The exponential is
the closed form of se(3) (Rodrigues' rotation with its left Jacobian ``V`` for the translation),
written out here because it is six lines and jaxlie / Lie libraries are not dependencies.
All corrections start at zero (the tracked poses) and are held small and smooth in time by

    R = l2 * mean_i |xi_i|^2 + smooth * mean_i |xi_{i-1} - 2 xi_i + xi_{i+1}|^2,

which also interpolates the correction of a frame that does not train (held out, gated out).
A correction common to every frame moves the reconstruction as a whole, with the field
following it at no cost in the loss: the images cannot see it, the prior keeps it at zero.

Coarse to fine (BARF, Lin et al. 2021): with ``c2f_end > 0`` the encoding's frequency ``k``
is weighted by ``(1 - cos(pi clip(alpha - k, 0, 1))) / 2`` with ``alpha`` rising linearly from 0
at ``c2f_start`` to ``L`` at ``c2f_end`` (fractions of the schedule), so the poses first align
on a smooth field.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np

from inrjax import settings


@dataclasses.dataclass(frozen=True)
class PoseRefineConfig:
    """Settings of the per-frame pose corrections.

    Attributes:
      enabled: learn a correction per frame (static: it adds ``[N, 6]`` params).
      lr_scale: their learning rate relative to the field's. 1 (with ``smooth`` 10): on V1 in the
        realistic world (the development volunteer, 2026-12-23) 10 with ``smooth`` 0.1 fitted
        0.29 mm / 0.18 deg RMS of noise onto a sweep whose true frame-to-frame error is
        0.11 mm / 0.01 deg, tripling it; these settings leave it as it was.
      l2: weight of their mean squared magnitude (``|rho|^2 + |v|^2``, per mm^2).
      smooth: weight of their mean squared second difference over frames (per mm^2): tracking
        errors are smooth in time (a fixed calibration, a latency along a smooth path).
      radius_mm: the arm at which a rotation is expressed in mm (``rho = omega * radius``).
      c2f_start, c2f_end: the BARF schedule of the encoding's frequencies, fractions of the
        fit's steps (``c2f_end = 0``: off, every frequency on from the start).
    """

    enabled: bool = False
    lr_scale: float = 1.0
    l2: float = 1e-3
    smooth: float = 10.0
    radius_mm: float = 50.0
    c2f_start: float = 0.0
    c2f_end: float = 0.0

    def __post_init__(self):
        for key in ("lr_scale", "l2", "smooth"):
            settings.at_least(f"inr.pose_refine.{key}", getattr(self, key), 0.0)
        settings.positive("inr.pose_refine.radius_mm", self.radius_mm)
        settings.at_least("inr.pose_refine.c2f_start", self.c2f_start, 0.0)
        if self.c2f_end != 0.0 and not self.c2f_start < self.c2f_end <= 1.0:
            raise settings.SettingError(f"inr.pose_refine.c2f_end={self.c2f_end}: must be 0 (off) or in "
                                        f"(c2f_start={self.c2f_start}, 1]")

    @property
    def coarse_to_fine(self) -> bool:
        return self.enabled and self.c2f_end > 0.0


def skew(w: jnp.ndarray) -> jnp.ndarray:
    """``[..., 3] -> [..., 3, 3]`` the cross-product matrix ``[w]_x``."""
    z = jnp.zeros_like(w[..., 0])
    return jnp.stack([jnp.stack([z, -w[..., 2], w[..., 1]], -1),
                      jnp.stack([w[..., 2], z, -w[..., 0]], -1),
                      jnp.stack([-w[..., 1], w[..., 0], z], -1)], -2)


def se3_exp(omega: jnp.ndarray, v: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
    """``exp`` of se(3): rotation vectors ``omega [..., 3]`` (rad) and ``v [..., 3]`` (mm) ->
    ``(R [..., 3, 3], t [..., 3])``."""
    rot_minus_eye, t = se3_exp_increment(omega, v)
    return jnp.eye(3, dtype=omega.dtype) + rot_minus_eye, t


def se3_exp_increment(omega: jnp.ndarray, v: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
    """:func:`se3_exp` as ``(R - I, t)``: exactly zero at zero, so a zero correction leaves a point's
    bits as they are. Below 0.1 rad the coefficients are their Taylor series to
    ``theta^4`` (truncation < 1e-9; the closed forms cancel catastrophically in float32 there), which
    also keeps the gradient finite at 0."""
    theta2 = jnp.sum(omega**2, -1)[..., None, None]
    small = theta2 < 1e-2
    safe = jnp.where(small, 1.0, theta2)
    theta = jnp.sqrt(safe)
    t4 = theta2 * theta2
    a = jnp.where(small, 1.0 - theta2 / 6.0 + t4 / 120.0, jnp.sin(theta) / theta)
    b = jnp.where(small, 0.5 - theta2 / 24.0 + t4 / 720.0, (1.0 - jnp.cos(theta)) / safe)
    c = jnp.where(small, 1.0 / 6.0 - theta2 / 120.0 + t4 / 5040.0, (theta - jnp.sin(theta)) / (safe * theta))
    k = skew(omega)
    k2 = k @ k
    left = jnp.eye(3, dtype=omega.dtype) + b * k + c * k2
    return a * k + b * k2, jnp.einsum("...ij,...j->...i", left, v)


def init_params(num_slots: int) -> dict:
    """Zero corrections ``{"xi": [N, 6]}`` (``rho`` mm of arc, then ``v`` mm)."""
    return {"xi": jnp.zeros((num_slots, 6), jnp.float32)}


def apply(xi: jnp.ndarray, centre: jnp.ndarray, world: jnp.ndarray, radius_mm: float) -> jnp.ndarray:
    """Points ``world [B, 3]`` (mm) of frames with corrections ``xi [B, 6]`` about centres
    ``centre [B, 3]`` (mm) -> the corrected points ``[B, 3]``."""
    turn, t = se3_exp_increment(xi[..., :3] / radius_mm, xi[..., 3:])
    return world + (jnp.einsum("...ij,...j->...i", turn, world - centre) + t)


def regulariser(xi: jnp.ndarray, l2: jnp.ndarray, smooth: jnp.ndarray) -> jnp.ndarray:
    """``R`` of the module docstring for ``xi [N, 6]``."""
    second = xi[2:] - 2.0 * xi[1:-1] + xi[:-2]
    return l2 * jnp.mean(jnp.sum(xi**2, -1)) + smooth * jnp.mean(jnp.sum(second**2, -1))


def frequency_weights(num_freqs: int, progress: jnp.ndarray, cfg: PoseRefineConfig) -> jnp.ndarray:
    """``[L]`` BARF weights of the encoding's frequencies at ``progress`` (fraction of the fit's steps)."""
    ramp = jnp.clip((progress - cfg.c2f_start) / (cfg.c2f_end - cfg.c2f_start), 0.0, 1.0)
    alpha = ramp * num_freqs
    x = jnp.clip(alpha - jnp.arange(num_freqs, dtype=jnp.float32), 0.0, 1.0)
    return 0.5 * (1.0 - jnp.cos(jnp.pi * x))


def summary(xi: np.ndarray, frames: np.ndarray, radius_mm: float) -> dict:
    """``metrics.json`` numbers of corrections ``xi [N, 6]`` over ``frames`` (indices): the RMS of
    the translations (mm) and rotations (degrees)."""
    x = np.asarray(xi, np.float64)[np.asarray(frames)]
    return {"pose_refine_translation_rms_mm": float(np.sqrt(np.mean(np.sum(x[:, 3:] ** 2, -1)))),
            "pose_refine_rotation_rms_deg": float(np.degrees(np.sqrt(np.mean(np.sum(x[:, :3] ** 2, -1))) / radius_mm))}
