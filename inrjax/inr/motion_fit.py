"""Where a training pixel lies in the canonical (exhale) anatomy, inside a fit's optimiser step.

:class:`MotionFit` is everything ``make_fit`` does differently with per-frame corrections: the
pose refinement (``inr.pose_refine``, :mod:`inrjax.inr.pose_refine`) moves a frame's points
as its corrected pose would, then the breathing correction (``motion=``,
:mod:`inrjax.inr.motion`, its non-rigid fields :mod:`inrjax.inr.deformation`) maps them to the
exhale anatomy; the oracle (``motion.field_from_truth``) maps them by the simulator's true
breathing instead. It owns the parameter tree ``{"field": <Field params>, "motion": {...},
"pose": {"xi"}}`` (each part only when on), the corrections' loss terms, and the schedule's
phases, which act on the step's pixel weights and on its Adam updates:

1. warm-up (``MotionConfig.warmup``, steps ``[0, warmup_steps)``): only the reference frames
   (breathing state ``<= reference_mm``) carry loss; the corrections are frozen;
2. registration (``MotionConfig.register``, the next ``register_steps``): every frame trains
   the corrections alone, the field frozen;
3. joint: both train, each correction at its own rate times the field's lr.

Built with neither it is the plain model: every method is the identity (or adds nothing), so
the fit's program is the plain one.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Callable

import jax
import jax.numpy as jnp
import numpy as np

from inrjax.inr import deformation
from inrjax.inr import motion as motion_lib
from inrjax.inr import pose_refine
from inrjax.inr.data import FitData

if TYPE_CHECKING:
    from inrjax.inr.train import Hyper

# A world-frame map of points seen at times: (points_mm [B, 3], t_s [B]) -> rest points_mm [B, 3].
TruthMap = Callable[[jnp.ndarray, jnp.ndarray], jnp.ndarray]


def frame_centres(W_T_I: jnp.ndarray, image_shape: tuple[int, int]) -> jnp.ndarray:
    """``[..., 3]`` world mm of the image centre of frames ``W_T_I [..., 4, 4]``."""
    h, w = image_shape
    return W_T_I[..., :3, 0] * (0.5 * (w - 1)) + W_T_I[..., :3, 1] * (0.5 * (h - 1)) + W_T_I[..., :3, 3]


@dataclasses.dataclass(frozen=True)
class MotionFit:
    """The corrections' part of one fit (build it with :meth:`plan`).

    Attributes:
      cfg: the breathing correction's settings; ``None``: none.
      num_slots: ``N``, padded frames (one residual / pose correction each).
      image_shape: ``(H, W)`` of the frames (their centres are the pose corrections' pivots).
      pose: the pose refinement's settings; ``None`` (or not enabled): none.
      truth_map: ``cfg.field_from_truth``: the simulator's breathing map (world mm, at the frame's time).
      warmup_steps: steps of the warm-up phase (0 without one).
      register_steps: steps of the registration phase after it (0 without one).
    """

    cfg: motion_lib.MotionConfig | None
    num_slots: int
    image_shape: tuple[int, int] = (1, 1)
    pose: pose_refine.PoseRefineConfig | None = None
    truth_map: TruthMap | None = None
    warmup_steps: int = 0
    register_steps: int = 0

    @classmethod
    def plan(cls, cfg: motion_lib.MotionConfig | None, num_slots: int, total_steps: int,
             image_shape: tuple[int, int] = (1, 1), pose: pose_refine.PoseRefineConfig | None = None,
             truth_map: TruthMap | None = None) -> "MotionFit":
        """The phases of ``cfg`` over a fit of ``total_steps`` optimiser steps (padding steps included)."""
        pose = pose if pose is not None and pose.enabled else None
        if cfg is not None and cfg.field_from_truth and truth_map is None:
            raise ValueError("motion.field_from_truth: this sweep has no true breathing map (simulated sweeps only)")
        if cfg is None:
            return cls(None, num_slots, image_shape, pose)
        return cls(cfg, num_slots, image_shape, pose, truth_map if cfg.field_from_truth else None,
                   warmup_steps=int(round(cfg.warmup * total_steps)),
                   register_steps=int(round(cfg.register * total_steps)))

    @property
    def active(self) -> bool:
        return self.cfg is not None or self.pose is not None

    @property
    def first_comparable_step(self) -> int:
        """``keep="best"`` compares epochs only after this step: the warm-up and registration
        phases' losses weigh different pixels or hold the field still."""
        return self.warmup_steps + self.register_steps

    def field_apply(self, apply_field: Callable) -> Callable:
        """``apply(params, points [..., 3] in [-1, 1]^3) -> (intensity, logits)`` of the fit's
        params from the field's own ``apply_field``: the canonical (exhale) field."""
        if not self.active:
            return apply_field
        return lambda params, p, *args: apply_field(params["field"], p, *args)

    def init_params(self, field_params: dict) -> dict:
        """The fit's starting params: the field's as they are (no correction), else
        ``{"field": field_params, "motion": ..., "pose": ...}`` with zero (or ``init_w``) corrections."""
        if not self.active:
            return field_params
        out = {"field": field_params}
        if self.cfg is not None:
            out["motion"] = motion_lib.init_params(self.num_slots, self.cfg)
        if self.pose is not None:
            out["pose"] = pose_refine.init_params(self.num_slots)
        return out

    def to_canonical(self, params: dict, data: FitData, world: jnp.ndarray, sid: jnp.ndarray,
                     breathing: bool = True) -> jnp.ndarray:
        """World mm ``[B, 3]`` of frames ``sid [B]`` -> the exhale anatomy's mm: the pose correction,
        then ``p - D_i(p)`` (or the true breathing map; ``breathing=False``: the pose correction only)."""
        if self.pose is not None:
            centre = frame_centres(data.W_T_I[sid], self.image_shape)
            world = pose_refine.apply(params["pose"]["xi"][sid], centre, world, self.pose.radius_mm)
        if self.cfg is None or not breathing:
            return world
        if self.truth_map is not None:
            return self.truth_map(world, data.time_s[sid])
        unit = (world - data.center_mm) / data.half_extent_mm
        return world - motion_lib.shift_mm(params["motion"], data.breath_mm[sid], sid, unit,
                                           data.breath_rate_mm_s[sid], self.cfg.field_bound)

    def frequency_weights(self, num_freqs: int, step: jnp.ndarray, total_steps: int):
        """The BARF weights ``[L]`` at ``step`` with a coarse-to-fine pose refinement, else None."""
        if self.pose is None or not self.pose.coarse_to_fine or num_freqs == 0:
            return None
        return pose_refine.frequency_weights(num_freqs, step / max(total_steps, 1), self.pose)

    def phase(self, step: jnp.ndarray, pixel_weight: jnp.ndarray, data: FitData, sid: jnp.ndarray):
        """The schedule's phase at ``step`` (``[]`` int32), for a batch of frames ``sid [B]``.

        Returns:
          ``(pixel_weight [B], joint, field_on)``: the weights with the warm-up's non-reference
          frames zeroed; ``joint`` (``[]`` bool, or Python ``True``) whether the corrections train;
          ``field_on`` whether the field trains.
        """
        joint, field_on = True, True
        if self.cfg is not None and self.warmup_steps:
            joint = step >= self.warmup_steps
            ref = (data.breath_mm[sid] <= self.cfg.reference_mm).astype(jnp.float32)
            pixel_weight = pixel_weight * jnp.where(joint, 1.0, ref)
        if self.cfg is not None and self.register_steps:
            field_on = (step < self.warmup_steps) | (step >= self.warmup_steps + self.register_steps)
        return pixel_weight, joint, field_on

    def add_penalties(self, loss: jnp.ndarray, params: dict, hyper: Hyper, data: FitData) -> jnp.ndarray:
        """``loss`` plus the corrections' regularisers and the pull of ``w`` to its start."""
        if self.pose is not None:
            loss = loss + pose_refine.regulariser(params["pose"]["xi"], hyper.pose_l2, hyper.pose_smooth)
        if self.cfg is None:
            return loss
        m = params["motion"]
        loss = loss + motion_lib.regulariser(m, hyper.motion_l2, hyper.motion_smooth)
        if "A" in m:
            fields = {k: m[k] for k in ("A", "B") if k in m}
            loss = loss + deformation.regulariser(fields, hyper.motion_field_smooth)
            loss = loss + deformation.fold_penalty(fields, jnp.max(data.breath_mm), jnp.max(jnp.abs(data.breath_rate_mm_s)),
                                                   data.half_extent_mm)
        return loss + motion_lib.w_prior_penalty(m, self.cfg)

    def scale_updates(self, updates: dict, hyper: Hyper, joint, field_on) -> dict:
        """Adam's updates of the fit's params with each correction's own learning rate
        (``Hyper.motion_lr_scale``, ``Hyper.pose_lr_scale``; 0: frozen at the start), ``w``'s
        (``w_lr_scale``), ``w`` held along ``hold_axis``, and each part frozen outside its
        phases (:meth:`phase`)."""
        if not self.active:
            return updates
        on = jnp.asarray(field_on, jnp.float32)  # the field is frozen while frames register to it
        out = {"field": jax.tree.map(lambda u: u * on, updates["field"])}
        if self.pose is not None:
            out["pose"] = jax.tree.map(lambda u: u * hyper.pose_lr_scale * jnp.asarray(joint, jnp.float32),
                                       updates["pose"])
        if self.cfg is None:
            return out
        scale = hyper.motion_lr_scale * jnp.asarray(joint, jnp.float32)  # frozen in the warm-up
        mot = jax.tree.map(lambda u: u * scale, updates["motion"])
        if self.cfg.w_lr_scale != 1.0:
            mot = {**mot, "w": mot["w"] * self.cfg.w_lr_scale}
        if self.cfg.hold_axis is not None:  # w keeps its start along the held axis
            a = jnp.asarray(self.cfg.hold_axis, jnp.float32)
            mot = {**mot, "w": mot["w"] - jnp.dot(mot["w"], a) * a}
        return {**out, "motion": mot}

    def corrected_poses(self, params: dict, data: FitData, W_T_I: np.ndarray, breathing: bool = True) -> np.ndarray:
        """``[N, 4, 4]`` float64 rigid poses of the frames in the canonical anatomy: each frame's pose
        correction (exact: its SE(3) about the frame centre), then the breathing correction's
        displacement at the frame centre as a translation (exact for the translation model; a
        non-rigid correction varies over the frame, and a pose cannot hold that: the fit itself
        maps every point exactly, the grid, coverage, compounding and held-out frames use these).
        Rigid on purpose: compounding the frames through the best affine plane map of the true
        breathing (V1, realistic world) gave ASSD 1.47 mm against 0.92 for the centre's translation.
        ``W_T_I`` as it is without corrections; ``breathing=False``: the refined poses only."""
        if not self.active or not isinstance(params, dict):
            return W_T_I
        params = jax.device_get(params)
        out = np.array(W_T_I, np.float64, copy=True)
        centre = np.asarray(frame_centres(jnp.asarray(out), self.image_shape), np.float64)  # [N, 3]
        n = len(out)
        if self.pose is not None:
            xi = np.asarray(params["pose"]["xi"], np.float64)[:n]
            rot, t = (np.asarray(a, np.float64) for a in
                      pose_refine.se3_exp(jnp.asarray(xi[:, :3] / self.pose.radius_mm), jnp.asarray(xi[:, 3:])))
            G = np.tile(np.eye(4), (n, 1, 1))
            G[:, :3, :3] = rot
            G[:, :3, 3] = centre + t - np.einsum("nij,nj->ni", rot, centre)
            out = G @ out
            centre = centre + t
        if self.cfg is None or not breathing:
            return out
        no_pose = dataclasses.replace(self, pose=None)
        c32 = jnp.asarray(centre, jnp.float32)
        moved = no_pose.to_canonical(params, data, c32, jnp.arange(n, dtype=jnp.int32))
        out[:, :3, 3] += np.asarray(moved - c32, np.float64)  # the shift, not the float32 points
        return out
