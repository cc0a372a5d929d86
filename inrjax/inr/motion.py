"""Breathing correction of a 4D fit: every frame mapped to the exhale reference (issue 10).

A frame recorded at breathing state ``s_i`` (mm of skin displacement from exhale, from the
probe trajectory: :func:`inrjax.breathing.phase.breathing_state_mm`) sees the anatomy moved by
``s_i w`` (the simulator's truth: ``w = (0, -cc_per_ap, ap_fraction)`` in the patient frame).
Its pixel at world point ``p`` (mm) is therefore explained by the canonical (exhale) field at

    q = p - s_i w - delta_i,

with ``w`` ``[3]`` (mm per mm of breathing state) learned for the sweep and ``delta_i`` ``[3]``
(mm) an optional per-frame residual translation (breathing that the probe trace misses:
hysteresis, a probe lagging the skin). Both start at zero, so the fit begins as the plain
model. A translation per frame cannot fold the anatomy (its Jacobian is the identity); the
residuals are kept small and smooth in time by

    R = l2 * mean_i |delta_i|^2 + smooth * mean_i |delta_{i-1} - 2 delta_i + delta_{i+1}|^2,

which also interpolates the residual of a frame that does not train (held out). The
canonical INR is sampled at ``s = 0``, so sampling, meshing and scoring are unchanged.

``nonrigid`` adds a displacement that varies over the box and with the breathing rate
(:mod:`inrjax.inr.deformation`: ``s_i A(x) + r_i B(x)``, hysteresis in ``B``);
``field_from_truth`` replaces the whole correction by the simulator's true breathing map (the
oracle of the non-rigid model, :class:`inrjax.inr.motion_fit.MotionFit`).

Warm-up (``warmup > 0``): for that fraction of the schedule only the reference frames
(``s_i <= reference_mm``, the exhale plateau) carry loss and the correction is frozen, so
the canonical field first takes its shape from frames that need no correction. Fitted
jointly from the start, the field blurs the aneurysm neck along the vessel to fit every
breathing state at ``w = 0`` and the cranio-caudal part of ``w`` is then barely learned
(issue 10: ~0 against a true -0.6 to -0.94 mm/mm); against a sharp reference the frames
at other states pull ``w`` where the vessel's calibre changes.
"""

from __future__ import annotations

import dataclasses
import math

import jax.numpy as jnp
import numpy as np

from inrjax import settings
from inrjax.inr import deformation


@dataclasses.dataclass(frozen=True)
class MotionConfig:
    """The correction's settings.

    Attributes:
      residual: learn the per-frame translations ``delta_i`` (static: it adds ``[N, 3]`` params).
      lr_scale: learning rate of the correction relative to the field's (``w`` has to travel
        ~1 mm/mm within the schedule; 0 freezes it at zero = the plain model).
      l2: weight of the residuals' mean squared magnitude, per mm^2.
      smooth: weight of their mean squared second difference over frames, per mm^2.
      warmup: fraction of the schedule's steps fitted on the reference frames alone, with the
        correction frozen (static; 0: joint from the first step).
      register: fraction of the steps after the warm-up in which every frame trains the
        correction alone, the field frozen (a registration of the frames to the reference
        field); then both train jointly (static).
      reference_mm: breathing state (mm) at or below which a frame is a reference frame.
      init_w: ``[3]`` starting ``w`` (mm/mm, world frame), e.g. from a respiratory-motion
        prior or an earlier estimate; ``None``: zero (the plain model). With ``lr_scale=0``
        and no residuals it is a fixed, known correction.
      hold_axis: ``[3]`` unit direction (world) along which ``w`` is held at its start: the
        fit moves only its component across it (``None``: all of ``w`` learns).
      w_lr_scale: ``w``'s learning rate relative to the residuals' (0: ``w`` held at its start,
        e.g. an image-based estimate, while the residuals still learn).
      w_prior: weight of ``|w - init_w|^2`` (per (mm/mm)^2) in the loss: a soft pull to the
        start (an estimate), so a long fit cannot trade ``w`` against the field (0: none).

      nonrigid: add the spatially varying fields ``A`` (and ``B``) of :mod:`inrjax.inr.deformation`
        (static: ``[n, n, n, 3]`` params each); they learn at ``w``'s rate.
      grid_points: ``n``, control points per axis of those fields (>= 4).
      hysteresis: with ``nonrigid``, the rate-driven field ``B`` too (static).
      field_bound: bound of each field component, mm per mm (``A``) or per mm/s (``B``).
      field_smooth: weight of the fields' membrane energy (squared control differences).
      field_from_truth: on simulated sweeps, map every point by the simulator's true breathing
        (the non-rigid oracle; nothing about the motion is learned).

    How ``w`` starts (:mod:`inrjax.inr.motion_start`; the fit itself reads only the fields above):
      w_from_truth: on simulated sweeps, fix ``w`` at the simulator's true motion (no residuals,
        not learned): the oracle that bounds what a learned ``w`` can reach.
      along_vessel: without ``init_w``, start ``w`` at the anatomy's shift along the sweep axis
        and along AP estimated from the images (:mod:`inrjax.breathing.along_vessel`), where
        that estimate is informative.
      hold_along_vessel: with ``along_vessel``, hold ``w``'s component along the sweep axis at
        that start (the estimate, or 0 where it is uninformative); the fit moves the rest.
      hold_estimate: with ``along_vessel``, hold all of ``w`` at the images' estimate where it
        is informative (``w_lr_scale = 0``; the residuals still learn); where it is not, ``w``
        learns from 0.
    """

    residual: bool = True
    lr_scale: float = 10.0
    l2: float = 1e-3
    smooth: float = 1e-1
    warmup: float = 0.0
    register: float = 0.0
    reference_mm: float = 1.0
    init_w: tuple[float, float, float] | None = None
    hold_axis: tuple[float, float, float] | None = None
    w_lr_scale: float = 1.0
    w_prior: float = 0.0
    w_from_truth: bool = False
    along_vessel: bool = False
    hold_along_vessel: bool = False
    hold_estimate: bool = False
    nonrigid: bool = False
    grid_points: int = 5
    hysteresis: bool = True
    field_bound: float = 1.0
    field_smooth: float = 1e-2
    field_from_truth: bool = False

    def __post_init__(self):
        for key in ("init_w", "hold_axis"):  # a YAML list -> a tuple (the config stays hashable)
            if getattr(self, key) is not None:
                object.__setattr__(self, key, tuple(float(x) for x in getattr(self, key)))
        if not 0.0 <= self.warmup < 1.0:
            raise settings.SettingError(f"motion.warmup={self.warmup}: must be a fraction of the schedule in [0, 1)")
        if not 0.0 <= self.register <= 1.0 - self.warmup:
            raise settings.SettingError(f"motion.register={self.register}: warm-up and registration exceed the schedule")
        if self.init_w is not None and (len(self.init_w) != 3 or not all(map(math.isfinite, self.init_w))):
            raise settings.SettingError(f"motion.init_w={self.init_w}: must be 3 finite numbers (mm/mm)")
        if self.hold_axis is not None and (len(self.hold_axis) != 3
                                           or not abs(math.hypot(*self.hold_axis) - 1.0) < 1e-6):
            raise settings.SettingError(f"motion.hold_axis={self.hold_axis}: must be a unit 3-vector")
        if not (math.isfinite(self.w_prior) and self.w_prior >= 0.0):
            raise settings.SettingError(f"motion.w_prior={self.w_prior}: must be finite and >= 0")
        settings.integer_at_least("motion.grid_points", self.grid_points, 4)
        settings.positive("motion.field_bound", self.field_bound)
        settings.at_least("motion.field_smooth", self.field_smooth, 0.0)
        if not (math.isfinite(self.w_lr_scale) and self.w_lr_scale >= 0.0):
            raise settings.SettingError(f"motion.w_lr_scale={self.w_lr_scale}: must be finite and >= 0")


def init_params(num_slots: int, cfg: MotionConfig) -> dict:
    """Starting correction ``{"w": [3], "delta": [N, 3]}``: ``w = cfg.init_w`` (default zero), zero
    residuals (``delta`` only with ``cfg.residual``), zero fields ``A``, ``B`` with ``cfg.nonrigid``."""
    p = {"w": jnp.zeros(3, jnp.float32) if cfg.init_w is None else jnp.asarray(cfg.init_w, jnp.float32)}
    if cfg.residual:
        p["delta"] = jnp.zeros((num_slots, 3), jnp.float32)
    if cfg.nonrigid:
        p.update(deformation.init_params(cfg.grid_points, cfg.hysteresis))
    return p


def shift_mm(params: dict, state_mm: jnp.ndarray, sid: jnp.ndarray, unit: jnp.ndarray | None = None,
             rate_mm_s: jnp.ndarray | None = None, bound: float = 1.0) -> jnp.ndarray:
    """``[..., 3]`` displacement (mm) of the anatomy in frames ``sid [...]`` at states ``state_mm [...]``;
    with the non-rigid fields, at the points ``unit [..., 3]`` (the fit's box) and rates ``rate_mm_s [...]``."""
    state_mm = jnp.asarray(state_mm, jnp.float32)
    out = state_mm[..., None] * params["w"]
    if "delta" in params:
        out = out + params["delta"][sid]
    if "A" in params:
        out = out + deformation.displacement_mm(params, unit, state_mm, jnp.asarray(rate_mm_s, jnp.float32), bound)
    return out


def regulariser(params: dict, l2: jnp.ndarray, smooth: jnp.ndarray) -> jnp.ndarray:
    """``R`` of the module docstring (0 without residuals)."""
    if "delta" not in params:
        return jnp.zeros((), jnp.float32)
    d = params["delta"]
    second = d[2:] - 2.0 * d[1:-1] + d[:-2]
    return l2 * jnp.mean(jnp.sum(d**2, -1)) + smooth * jnp.mean(jnp.sum(second**2, -1))


def w_prior_penalty(params: dict, cfg: MotionConfig) -> jnp.ndarray:
    """``cfg.w_prior * |w - init_w|^2`` (``init_w`` default zero)."""
    if cfg.w_prior == 0.0:
        return jnp.zeros((), jnp.float32)
    w0 = jnp.zeros(3, jnp.float32) if cfg.init_w is None else jnp.asarray(cfg.init_w, jnp.float32)
    return cfg.w_prior * jnp.sum((params["w"] - w0) ** 2)


def summary(params: dict, frames: jnp.ndarray | None = None) -> dict:
    """Host-side numbers for ``metrics.json``: ``motion_w`` and the residuals' RMS / max (mm)."""
    out = {"motion_w": [float(x) for x in np.asarray(params["w"])]}
    if "delta" in params:
        d = np.asarray(params["delta"])
        if frames is not None:
            d = d[np.asarray(frames)]
        n = np.linalg.norm(d, axis=-1)
        out.update(motion_delta_rms_mm=float(np.sqrt(np.mean(n**2))), motion_delta_max_mm=float(n.max()),
                   motion_delta_mean_mm=[float(x) for x in d.mean(0)])
    return out
