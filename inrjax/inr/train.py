"""One INR fit as one compiled program (DESIGN: "How a fit runs").

``make_fit(model_cfg, train_cfg, num_slots, image_shape)`` returns pure functions
``init(key, data, hyper) -> FitState`` and ``run_chunk(state, data, hyper) -> (state, metrics)``;
a chunk is a ``lax.scan`` over ``train_cfg.steps_per_chunk`` optimiser steps. The host loop
(:func:`inrjax.inr.loop.run_fit`) only checkpoints, logs and draws the progress bar. A cohort is
``jit(vmap(run_chunk))``.

``make_fit`` assembles three concerns, each in its own module:

- :mod:`inrjax.inr.batching`: what a step trains on (slice or pixel batches, padding slots,
  the keys of each draw) and the scan of a chunk's steps;
- :mod:`inrjax.inr.keep`: which parameters the fit returns (last, best, ema);
- :mod:`inrjax.inr.motion_fit`: the breathing correction's part of the step (``motion=``).
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Literal, NamedTuple

import flax.struct
import jax
import jax.numpy as jnp
import optax

from inrjax import settings
from inrjax.inr import keep
from inrjax.inr import motion as motion_lib
from inrjax.inr.batching import Batch, Batching
from inrjax.inr.data import FitData
from inrjax.inr import micro_batch
from inrjax.inr.losses import masked_loss, point_losses
from inrjax.inr.motion_fit import MotionFit, TruthMap
from inrjax.inr.pose_refine import PoseRefineConfig
from inrjax.inr.siren import ModelConfig, make_field

# Python-side count of how often run_chunk was traced (tests assert it compiles once).
TRACE_COUNT = {"run_chunk": 0}


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """Static schedule of a fit.

    Attributes:
      name: the preset's name (``fast``, ``paper``), for tables.
      batch: ``"slice"`` (paper: one slice per step) or ``"pixels"`` (:mod:`inrjax.inr.batching`).
      batch_size: pixels per step for ``batch="pixels"``.
      epochs: passes over the training slices for ``batch="slice"``.
      steps: optimiser steps for ``batch="pixels"``.
      steps_per_chunk: steps per compiled scan (``batch="slice"``: rounded to whole epochs).
      lr: Adam learning rate (paper: 1e-3); can be overridden per fit by ``Hyper.lr``.
      lr_final_factor: cosine decay from ``lr`` to ``lr * lr_final_factor`` (1 = constant).
      semantic_lambda: weight of the cross-entropy term (paper: 1).
      checkpoint_every: checkpoint after this many chunks.
      slab_mm: thickness (mm) of the slab each frame stands for: every training point is moved
        off its frame's plane by a uniform random offset in ``[-slab/2, slab/2]`` along the
        plane's normal (0: on the plane, the paper). A real probe's elevational beam is a few
        mm thick; the offset also carries each frame's labels into the gaps between frames,
        where the field is otherwise unconstrained.
      grad_clip_norm: clip the gradient's global norm to this before Adam (0: off, the default).
        The paper network's loss spikes and then rises on long constant-lr schedules
        (docs/bench-history.md, 2026-12-15, b97717b); clipping bounds how far one large gradient moves Adam.
      adam_eps: Adam's epsilon, added to ``sqrt(v)`` (1e-8, optax's default). A larger one caps
        the step of coordinates whose gradients have been near zero; at 1e-6 the paper network's
        loss spikes come sooner, not later (docs/bench-history.md, 2026-12-15, 0ad4b95).
      keep: which parameters the fit returns in ``FitState.kept_params`` (:mod:`inrjax.inr.keep`):
        ``"last"`` (the final step's, the paper), ``"best"`` (the end of the epoch with the lowest
        mean training loss; pixel batches: the chunk's) or ``"ema"`` (a moving average).
      ema_decay: ``keep="ema"``'s decay per step (0.999: a time constant of 1000 steps).
      micro_batches: compute each step's gradient as the sum over this many micro-batches of its
        points (:mod:`inrjax.inr.micro_batch`: the same loss to float rounding, one optimiser step;
        smaller activations, for the GPU's L2 cache). 1: the whole batch at once.
    """

    name: str = "custom"
    batch: Literal["slice", "pixels"] = "pixels"
    batch_size: int = 4096
    epochs: int = 1000
    steps: int = 2000
    steps_per_chunk: int = 100
    lr: float = 1e-3
    lr_final_factor: float = 1.0
    semantic_lambda: float = 1.0
    checkpoint_every: int = 1
    slab_mm: float = 0.0
    grad_clip_norm: float = 0.0
    adam_eps: float = 1e-8
    keep: Literal["last", "best", "ema"] = "last"
    ema_decay: float = 0.999
    micro_batches: int = 1

    def __post_init__(self) -> None:
        # Refused when the config is built, before any work: e.g. steps_per_chunk=0 would divide
        # by zero, batch_size=0 or lr=0 would "train" on nothing and exit 0.
        settings.one_of("train.batch", self.batch, ("slice", "pixels"))
        for key in ("batch_size", "epochs", "steps", "steps_per_chunk", "checkpoint_every", "micro_batches"):
            settings.integer_at_least(f"train.{key}", getattr(self, key), 1)
        settings.positive("train.lr", self.lr)
        settings.positive("train.adam_eps", self.adam_eps)
        for key in ("lr_final_factor", "semantic_lambda", "slab_mm", "grad_clip_norm"):
            settings.at_least(f"train.{key}", getattr(self, key), 0.0)
        settings.one_of("train.keep", self.keep, keep.KEEP_POLICIES)
        settings.open_interval("train.ema_decay", self.ema_decay, 0.0, 1.0)


@flax.struct.dataclass
class Hyper:
    """Continuous knobs, traced, so they can be vmapped over (STYLE habit 3).

    ``motion_*``: the breathing correction's lr scale and regulariser weights
    (:class:`~inrjax.inr.motion.MotionConfig`); read only by a fit made with ``motion=``.
    ``pose_*``: the pose refinement's (:class:`~inrjax.inr.pose_refine.PoseRefineConfig`).
    """

    lr: jnp.ndarray
    semantic_lambda: jnp.ndarray
    motion_lr_scale: jnp.ndarray = 0.0
    motion_l2: jnp.ndarray = 0.0
    motion_smooth: jnp.ndarray = 0.0
    motion_field_smooth: jnp.ndarray = 0.0
    pose_lr_scale: jnp.ndarray = 0.0
    pose_l2: jnp.ndarray = 0.0
    pose_smooth: jnp.ndarray = 0.0

    @classmethod
    def from_config(cls, cfg: TrainConfig, motion: motion_lib.MotionConfig | None = None,
                    pose: PoseRefineConfig | None = None) -> "Hyper":
        m = motion or motion_lib.MotionConfig(lr_scale=0.0, l2=0.0, smooth=0.0, field_smooth=0.0)
        r = pose if pose is not None and pose.enabled else PoseRefineConfig(lr_scale=0.0, l2=0.0, smooth=0.0)
        f32 = lambda x: jnp.asarray(x, jnp.float32)  # noqa: E731
        return cls(lr=f32(cfg.lr), semantic_lambda=f32(cfg.semantic_lambda), motion_lr_scale=f32(m.lr_scale),
                   motion_l2=f32(m.l2), motion_smooth=f32(m.smooth), motion_field_smooth=f32(m.field_smooth),
                   pose_lr_scale=f32(r.lr_scale), pose_l2=f32(r.l2), pose_smooth=f32(r.smooth))


@flax.struct.dataclass
class FitState:
    """Everything a fit needs to continue: checkpointed whole.

    Attributes:
      params: Flax params of :class:`~inrjax.inr.siren.Field`; with per-frame corrections
        ``{"field": <those>, "motion": {"w", "delta", ...}, "pose": {"xi"}}`` (one optax state over all).
      opt_state: optax state.
      step: ``[]`` int32, optimiser steps scheduled so far (padding steps included).
      key: the fit's root PRNG key (raw uint32 ``[2]``).
      center_mm, half_extent_mm: ``[3]`` normalisation, world mm <-> [-1, 1]^3.
      kept_params: the parameters the fit returns (:attr:`TrainConfig.keep`), same tree as
        ``params``; read these, not ``params``, for the trained field.
      kept_loss: ``[]`` float32, ``keep="best"``: the mean training loss of the kept epoch (inf
        before the first); otherwise the mean loss of the last chunk.
      kept_step: ``[]`` int32, the step count at which ``kept_params`` were taken (``keep="ema"``:
        the number of (active) steps averaged).
    """

    params: dict
    opt_state: optax.OptState
    step: jnp.ndarray
    key: jnp.ndarray
    center_mm: jnp.ndarray
    half_extent_mm: jnp.ndarray
    kept_params: dict
    kept_loss: jnp.ndarray
    kept_step: jnp.ndarray


class Fit(NamedTuple):
    """The pure functions of one fit and its static schedule (from :func:`make_fit`).

    Attributes:
      init: ``(key, data, hyper) -> FitState``.
      run_chunk: ``(state, data, hyper) -> (state, metrics)``, ``steps_per_chunk`` steps; metrics
        are ``[]`` means over the chunk's active steps (``loss``, ``mse``, ``ce``) with
        ``active_steps``, ``kept_loss`` and ``kept_step``.
      apply: ``(params, points [..., 3] in [-1, 1]^3) -> (intensity, logits)`` of the trained
        (canonical) field.
      total_steps, steps_per_chunk: optimiser steps of the fit and of one chunk.
      samples_per_step: samples each active step evaluates.
      batch_kind: ``"slice"`` or ``"pixels"``.
      corrections: the per-frame corrections (pose refinement, breathing correction) of the fit:
        :meth:`~inrjax.inr.motion_fit.MotionFit.corrected_poses` gives the poses they imply.
    """

    init: Callable
    run_chunk: Callable
    apply: Callable
    total_steps: int
    steps_per_chunk: int
    samples_per_step: int
    batch_kind: str
    corrections: MotionFit

    @property
    def num_chunks(self) -> int:
        return self.total_steps // self.steps_per_chunk


def normalise(points_mm: jnp.ndarray, center: jnp.ndarray, half: jnp.ndarray) -> jnp.ndarray:
    """World mm ``[..., 3]`` -> [-1, 1]^3."""
    return (points_mm - center) / half


def make_optimizer(hyper: Hyper, cfg: TrainConfig, decay_steps: int) -> optax.GradientTransformation:
    """Adam with a (traced) learning rate and an optional cosine decay."""
    alpha = cfg.lr_final_factor

    def scale(count):
        frac = jnp.minimum(count / max(decay_steps, 1), 1.0)
        return -hyper.lr * (alpha + (1 - alpha) * 0.5 * (1 + jnp.cos(jnp.pi * frac)))

    adam = [optax.scale_by_adam(eps=cfg.adam_eps), optax.scale_by_schedule(scale)]
    if cfg.grad_clip_norm > 0:
        adam.insert(0, optax.clip_by_global_norm(cfg.grad_clip_norm))
    return optax.chain(*adam)


def make_fit(model_cfg: ModelConfig, train_cfg: TrainConfig, num_slots: int, image_shape: tuple[int, int],
             pixels_per_slice: int | None = None, motion: motion_lib.MotionConfig | None = None,
             truth_map: TruthMap | None = None) -> Fit:
    """Build the pure functions of one fit.

    Args:
      model_cfg: the network.
      train_cfg: the schedule.
      num_slots: padded number of frames N of the :class:`FitData` (static).
      image_shape: ``(H, W)``.
      pixels_per_slice: ``batch="slice"`` only: evaluate just the first this-many entries of
        ``FitData.pixel_table`` (the in-fan pixels) instead of all ``H * W`` pixels of the slice.
        Pass ``int(data.num_pixels)`` (the largest over a cohort). The loss is the same (the
        out-of-fan pixels have weight 0), the work is the fan's fraction of it (2/3 for the
        default convex probe). Default ``None``: every pixel, as the paper writes it.
      motion: fit every frame with a breathing correction (:mod:`inrjax.inr.motion`): frame
        ``i``'s points move by ``-(FitData.breath_mm[i] w + delta_i)`` before the field sees
        them. ``Fit.apply`` is then the canonical (exhale) field of ``params["field"]``; its
        knobs come from ``Hyper.from_config(train_cfg, motion, model_cfg.pose_refine)``. ``None``:
        the plain model. ``model_cfg.pose_refine.enabled`` adds per-frame pose corrections
        (:mod:`inrjax.inr.pose_refine`).
      truth_map: ``motion.field_from_truth``'s true breathing map (world mm, at ``FitData.time_s``).
    """
    init_field, apply_field = make_field(model_cfg)
    batching = Batching.plan(train_cfg, num_slots, image_shape, pixels_per_slice)
    total_steps = batching.total_steps
    correction = MotionFit.plan(motion, num_slots, total_steps, image_shape, model_cfg.pose_refine, truth_map)
    apply = correction.field_apply(apply_field)

    def init(key: jax.Array, data: FitData, hyper: Hyper) -> FitState:
        k_params, k_train = jax.random.split(key)
        params = correction.init_params(init_field(k_params))
        opt = make_optimizer(hyper, train_cfg, total_steps)
        return FitState(
            params=params, opt_state=opt.init(params), step=jnp.asarray(0, jnp.int32),
            key=k_train, center_mm=data.center_mm, half_extent_mm=data.half_extent_mm,
            kept_params=jax.tree.map(jnp.copy, params), kept_loss=jnp.asarray(jnp.inf, jnp.float32),
            kept_step=jnp.asarray(0, jnp.int32),
        )

    def train_step(state: FitState, data: FitData, hyper: Hyper, batch: Batch):
        """One Adam step on ``batch``; returns the state (``step`` not advanced) and ``[]`` losses."""
        world, sid, it, lt, pw, sw = batch
        pw, joint, field_on = correction.phase(state.step, pw, data, sid)

        weights = correction.frequency_weights(model_cfg.num_freqs, state.step, total_steps)

        def field(params, world_mm, slice_ids):
            unit = normalise(correction.to_canonical(params, data, world_mm, slice_ids), data.center_mm,
                             data.half_extent_mm)
            return apply(params, unit) if weights is None else apply(params, unit, weights)

        if train_cfg.micro_batches == 1:
            def loss_fn(params):
                ip, logits = field(params, world, sid)
                loss, parts = masked_loss(ip, logits, it, lt, pw, sw, hyper.semantic_lambda)
                return correction.add_penalties(loss, params, hyper, data), parts

            (loss, parts), grads = jax.value_and_grad(loss_fn, has_aux=True)(state.params)
        else:
            def point_terms(params, w_, s_, i_, l_):
                return point_losses(*field(params, w_, s_), i_, l_)

            (loss, parts), grads = micro_batch.value_and_grad(point_terms, state.params, (world, sid, it, lt, pw, sw),
                                                              train_cfg.micro_batches, hyper.semantic_lambda)
            penalty, g_pen = jax.value_and_grad(
                lambda p: correction.add_penalties(jnp.zeros(()), p, hyper, data))(state.params)
            loss, grads = loss + penalty, jax.tree.map(jnp.add, grads, g_pen)
        opt = make_optimizer(hyper, train_cfg, total_steps)
        updates, opt_state = opt.update(grads, state.opt_state, state.params)
        updates = correction.scale_updates(updates, hyper, joint, field_on)
        state = state.replace(params=optax.apply_updates(state.params, updates), opt_state=opt_state)
        return keep.keep_after_step(state, train_cfg.keep, train_cfg.ema_decay), {"loss": loss, **parts}

    def end_of_epoch(state: FitState, step_metrics: dict) -> FitState:
        return keep.keep_after_epoch(state, step_metrics, train_cfg.keep, correction.first_comparable_step)

    def run_chunk(state: FitState, data: FitData, hyper: Hyper):
        """``steps_per_chunk`` steps in one scan; metrics averaged over the active steps."""
        TRACE_COUNT["run_chunk"] += 1
        state, m = batching.scan_chunk(state, data, lambda s, b: train_step(s, data, hyper, b), end_of_epoch)
        n = jnp.maximum(m["active"].sum(), 1.0)
        out = {k: (v * m["active"]).sum() / n for k, v in m.items() if k != "active"}
        state = keep.keep_after_chunk(state, out["loss"], train_cfg.keep)
        return state, {**out, "active_steps": m["active"].sum(), "kept_loss": state.kept_loss,
                       "kept_step": state.kept_step}

    return Fit(init, run_chunk, apply, total_steps, batching.steps_per_chunk, batching.samples_per_step,
               train_cfg.batch, correction)
