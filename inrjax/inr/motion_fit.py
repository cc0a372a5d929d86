"""The breathing correction (:mod:`inrjax.inr.motion`) inside a fit's optimiser step.

:class:`MotionFit` is everything ``make_fit`` does differently with ``motion=``: the parameter
tree ``{"field": <Field params>, "motion": {"w", "delta"}}``, the points the field sees, the
correction's loss terms, and the schedule's phases, which act on the step's pixel weights and
on its Adam updates:

1. warm-up (``MotionConfig.warmup``, steps ``[0, warmup_steps)``): only the reference frames
   (breathing state ``<= reference_mm``) carry loss; the correction is frozen;
2. registration (``MotionConfig.register``, the next ``register_steps``): every frame trains
   the correction alone, the field frozen;
3. joint: both train, the correction at ``Hyper.motion_lr_scale`` times the field's lr.

Built with ``cfg=None`` it is the plain model: every method is the identity (or adds nothing),
so the fit's program is the plain one.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Callable

import jax
import jax.numpy as jnp

from inrjax.inr import motion as motion_lib
from inrjax.inr.data import FitData

if TYPE_CHECKING:
    from inrjax.inr.train import Hyper


@dataclasses.dataclass(frozen=True)
class MotionFit:
    """The correction's part of one fit (build it with :meth:`plan`).

    Attributes:
      cfg: the correction's settings; ``None``: the plain model.
      num_slots: ``N``, padded frames (one residual ``delta_i`` each).
      warmup_steps: steps of the warm-up phase (0 without one).
      register_steps: steps of the registration phase after it (0 without one).
    """

    cfg: motion_lib.MotionConfig | None
    num_slots: int
    warmup_steps: int = 0
    register_steps: int = 0

    @classmethod
    def plan(cls, cfg: motion_lib.MotionConfig | None, num_slots: int, total_steps: int) -> "MotionFit":
        """The phases of ``cfg`` over a fit of ``total_steps`` optimiser steps (padding steps included)."""
        if cfg is None:
            return cls(None, num_slots)
        return cls(cfg, num_slots, warmup_steps=int(round(cfg.warmup * total_steps)),
                   register_steps=int(round(cfg.register * total_steps)))

    @property
    def first_comparable_step(self) -> int:
        """``keep="best"`` compares epochs only after this step: the warm-up and registration
        phases' losses weigh different pixels or hold the field still."""
        return self.warmup_steps + self.register_steps

    def field_apply(self, apply_field: Callable) -> Callable:
        """``apply(params, points [..., 3] in [-1, 1]^3) -> (intensity, logits)`` of the fit's
        params from the field's own ``apply_field``: the canonical (exhale) field of
        ``params["field"]`` with a correction."""
        if self.cfg is None:
            return apply_field

        def apply(params, p):
            return apply_field(params["field"], p)
        return apply

    def init_params(self, field_params: dict) -> dict:
        """The fit's starting params: the field's as they are (the plain model's, same key), with a
        correction ``{"field": field_params, "motion": <zero or init_w correction>}``."""
        if self.cfg is None:
            return field_params
        return {"field": field_params, "motion": motion_lib.init_params(self.num_slots, self.cfg)}

    def to_canonical(self, params: dict, data: FitData, world: jnp.ndarray, sid: jnp.ndarray) -> jnp.ndarray:
        """World mm ``[B, 3]`` of frames ``sid [B]`` -> the exhale anatomy's mm, ``p - s_i w - delta_i``."""
        if self.cfg is None:
            return world
        return world - motion_lib.shift_mm(params["motion"], data.breath_mm[sid], sid)

    def phase(self, step: jnp.ndarray, pixel_weight: jnp.ndarray, data: FitData, sid: jnp.ndarray):
        """The schedule's phase at ``step`` (``[]`` int32), for a batch of frames ``sid [B]``.

        Returns:
          ``(pixel_weight [B], joint, field_on)``: the weights with the warm-up's non-reference
          frames zeroed; ``joint`` (``[]`` bool, or Python ``True``) whether the correction trains;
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

    def add_penalties(self, loss: jnp.ndarray, params: dict, hyper: Hyper) -> jnp.ndarray:
        """``loss`` plus the residuals' regulariser ``R`` and the pull of ``w`` to its start."""
        if self.cfg is None:
            return loss
        loss = loss + motion_lib.regulariser(params["motion"], hyper.motion_l2, hyper.motion_smooth)
        return loss + motion_lib.w_prior_penalty(params["motion"], self.cfg)

    def scale_updates(self, updates: dict, hyper: Hyper, joint, field_on) -> dict:
        """Adam's updates of the fit's params with the correction's own learning rate
        (``Hyper.motion_lr_scale``; 0: frozen at its start), ``w``'s (``w_lr_scale``), ``w``
        held along ``hold_axis``, and each part frozen outside its phases (:meth:`phase`)."""
        if self.cfg is None:
            return updates
        scale = hyper.motion_lr_scale * jnp.asarray(joint, jnp.float32)  # frozen in the warm-up
        on = jnp.asarray(field_on, jnp.float32)  # the field is frozen while frames register to it
        mot = jax.tree.map(lambda u: u * scale, updates["motion"])
        if self.cfg.w_lr_scale != 1.0:
            mot = {**mot, "w": mot["w"] * self.cfg.w_lr_scale}
        if self.cfg.hold_axis is not None:  # w keeps its start along the held axis
            a = jnp.asarray(self.cfg.hold_axis, jnp.float32)
            mot = {**mot, "w": mot["w"] - jnp.dot(mot["w"], a) * a}
        return {"field": jax.tree.map(lambda u: u * on, updates["field"]), "motion": mot}
