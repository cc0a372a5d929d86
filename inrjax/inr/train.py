"""One INR fit as one compiled program (DESIGN: "How a fit runs").

``make_fit(model_cfg, train_cfg, num_slots)`` returns pure functions
``init(key, data, hyper) -> FitState`` and ``run_chunk(state, data, hyper) ->
(state, metrics)``; a chunk is a ``lax.scan`` over ``train_cfg.steps_per_chunk``
optimiser steps. The host loop (:func:`inrjax.inr.loop.fit`) only checkpoints,
logs and draws the progress bar. A cohort is ``jit(vmap(run_chunk))``.

Two batch kinds:
- ``slice`` (the paper's schedule): one step = all pixels of one training slice; an
  epoch visits every training slice once in a random order.
- ``pixels``: one step = ``batch_size`` pixels drawn uniformly over all training slices.

Keys: ``state.key`` is the fit's root; step ``s`` uses ``fold_in(key, s)`` (and the
epoch order ``fold_in(fold_in(key, epoch), slot)``), so no key is reused and a resumed
fit draws exactly what an uninterrupted one would.
"""

from __future__ import annotations

import dataclasses
from typing import Callable, NamedTuple

import flax.struct
import jax
import jax.numpy as jnp
import optax

from inrjax import settings
from inrjax.inr.data import FitData
from inrjax.inr import motion as motion_lib
from inrjax.inr.losses import masked_loss
from inrjax.inr.siren import ModelConfig, make_field

# Python-side count of how often run_chunk was traced (tests assert it compiles once).
TRACE_COUNT = {"run_chunk": 0}


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """Static schedule of a fit.

    Attributes:
      name: the preset's name (``fast``, ``paper``), for tables.
      batch: ``"slice"`` (paper: one slice per step) or ``"pixels"``.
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
        (bench/NOTES.md, session 13); clipping bounds how far one large gradient moves Adam.
      adam_eps: Adam's epsilon, added to ``sqrt(v)`` (1e-8, optax's default). A larger one caps
        the step of coordinates whose gradients have been near zero; at 1e-6 the paper network's
        loss spikes come sooner, not later (bench/NOTES.md, session 14).
      keep: which parameters the fit returns in ``FitState.kept_params``: ``"last"`` (the final
        step's, the paper), ``"best"`` (those at the end of the epoch with the lowest mean training
        loss; with ``batch="pixels"`` the chunk's), or ``"ema"`` (an exponential moving average of
        the parameters over the active steps, decay ``ema_decay``, started as a running mean so
        the initial parameters carry no weight). The paper network's loss
        spikes every few tens of epochs on long schedules, and a fit can end inside one
        (bench/NOTES.md, session 14); ``"best"`` returns the parameters from before it.
      ema_decay: ``keep="ema"``'s decay per step (0.999: a time constant of 1000 steps).
    """

    name: str = "custom"
    batch: str = "pixels"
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
    keep: str = "last"
    ema_decay: float = 0.999

    def __post_init__(self) -> None:
        # Refused when the config is built, before any work: e.g. steps_per_chunk=0 would divide
        # by zero, batch_size=0 or lr=0 would "train" on nothing and exit 0.
        settings.one_of("train.batch", self.batch, ("slice", "pixels"))
        for key in ("batch_size", "epochs", "steps", "steps_per_chunk", "checkpoint_every"):
            settings.integer_at_least(f"train.{key}", getattr(self, key), 1)
        settings.positive("train.lr", self.lr)
        settings.positive("train.adam_eps", self.adam_eps)
        for key in ("lr_final_factor", "semantic_lambda", "slab_mm", "grad_clip_norm"):
            settings.at_least(f"train.{key}", getattr(self, key), 0.0)
        settings.one_of("train.keep", self.keep, ("last", "best", "ema"))
        settings.open_interval("train.ema_decay", self.ema_decay, 0.0, 1.0)


@flax.struct.dataclass
class Hyper:
    """Continuous knobs, traced, so they can be vmapped over (STYLE habit 3).

    ``motion_*``: the breathing correction's lr scale and regulariser weights
    (:class:`~inrjax.inr.motion.MotionConfig`); read only by a fit made with ``motion=``.
    """

    lr: jnp.ndarray
    semantic_lambda: jnp.ndarray
    motion_lr_scale: jnp.ndarray = 0.0
    motion_l2: jnp.ndarray = 0.0
    motion_smooth: jnp.ndarray = 0.0

    @classmethod
    def from_config(cls, cfg: TrainConfig, motion: motion_lib.MotionConfig | None = None) -> "Hyper":
        m = motion or motion_lib.MotionConfig(lr_scale=0.0, l2=0.0, smooth=0.0)
        f32 = lambda x: jnp.asarray(x, jnp.float32)  # noqa: E731
        return cls(lr=f32(cfg.lr), semantic_lambda=f32(cfg.semantic_lambda), motion_lr_scale=f32(m.lr_scale),
                   motion_l2=f32(m.l2), motion_smooth=f32(m.smooth))


@flax.struct.dataclass
class FitState:
    """Everything a fit needs to continue: checkpointed whole.

    Attributes:
      params: Flax params of :class:`~inrjax.inr.siren.Field`; with a motion correction
        ``{"field": <those>, "motion": {"w", "delta"}}`` (one optax state over both).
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
    init: Callable
    run_chunk: Callable
    apply: Callable
    total_steps: int
    steps_per_chunk: int
    samples_per_step: int
    batch_kind: str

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


def off_plane(T: jnp.ndarray, world: jnp.ndarray, key: jax.Array, slab_mm: float) -> jnp.ndarray:
    """``world [B, 3]`` (mm) moved along the normals of frames ``T [B, 4, 4]`` (or one ``[4, 4]``)
    by ``U(-slab/2, slab/2)`` mm each; unchanged for ``slab_mm <= 0``.

    The normal is taken from the in-plane columns, so a calibration that scales the
    out-of-plane column (PLUS) does not scale the offset.
    """
    if slab_mm <= 0:
        return world
    n = jnp.cross(T[..., :3, 0], T[..., :3, 1])
    n = n / jnp.linalg.norm(n, axis=-1, keepdims=True)
    e = (jax.random.uniform(key, world.shape[:-1] + (1,)) - 0.5) * slab_mm
    return world + n * e


def keep_if_best(state: FitState, loss: jnp.ndarray, active_steps: jnp.ndarray,
                 first_comparable_step: int) -> FitState:
    """``keep="best"``: take ``state.params`` if ``loss`` (the mean over the epoch or chunk just
    ended, ``active_steps`` of them) beats the kept one.

    Pure and elementwise in the fit, so ``jax.vmap`` over a cohort decides per volunteer. Taken
    only if strictly lower (a tie keeps the earlier epoch; a NaN loss is never taken), if the
    epoch had an active step, and if ``state.step > first_comparable_step`` (the motion
    schedule's warm-up and registration phases are over).
    """
    better = (active_steps > 0) & (state.step > first_comparable_step) & (loss < state.kept_loss)
    kept = jax.tree.map(lambda k, p: jnp.where(better, p, k), state.kept_params, state.params)
    return state.replace(kept_params=kept, kept_loss=jnp.where(better, loss, state.kept_loss),
                         kept_step=jnp.where(better, state.step, state.kept_step))


def make_fit(model_cfg: ModelConfig, train_cfg: TrainConfig, num_slots: int, image_shape: tuple[int, int],
             pixels_per_slice: int | None = None, motion: motion_lib.MotionConfig | None = None) -> Fit:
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
        knobs come from ``Hyper.from_config(train_cfg, motion)``. ``None``: the plain model.
    """
    init_field, field_apply = make_field(model_cfg)
    if motion is None:
        apply = field_apply
    else:
        def apply(params, p):
            return field_apply(params["field"], p)
    h, w = image_shape
    if pixels_per_slice is not None and not 0 < pixels_per_slice <= h * w:
        raise ValueError(f"make_fit: pixels_per_slice={pixels_per_slice} not in (0, {h * w}]")
    if train_cfg.batch == "slice":
        epochs_per_chunk = max(1, train_cfg.steps_per_chunk // num_slots)
        while train_cfg.epochs % epochs_per_chunk:
            epochs_per_chunk -= 1
        steps_per_chunk = epochs_per_chunk * num_slots
        total_steps = train_cfg.epochs * num_slots
        samples_per_step = h * w if pixels_per_slice is None else pixels_per_slice
    elif train_cfg.batch == "pixels":
        steps_per_chunk = min(train_cfg.steps_per_chunk, train_cfg.steps)
        if train_cfg.steps % steps_per_chunk:
            raise ValueError(f"train.steps={train_cfg.steps} is not a multiple of steps_per_chunk={steps_per_chunk}")
        total_steps = train_cfg.steps
        samples_per_step = train_cfg.batch_size
    else:
        raise ValueError(f"train.batch must be 'slice' or 'pixels', got {train_cfg.batch!r}")

    warmup_steps = int(round(motion.warmup * total_steps)) if motion is not None else 0
    register_steps = int(round(motion.register * total_steps)) if motion is not None else 0
    if train_cfg.keep not in ("last", "best", "ema"):
        raise ValueError(f"train.keep must be 'last', 'best' or 'ema', got {train_cfg.keep!r}")
    if train_cfg.keep == "ema" and not 0.0 < train_cfg.ema_decay < 1.0:
        raise ValueError(f"train.ema_decay: must be in (0, 1) for keep='ema', got {train_cfg.ema_decay!r}")
    # keep="best" compares epochs only once the motion schedule's warm-up and registration
    # phases are over: their losses weigh different pixels or hold the field still.
    first_comparable_step = warmup_steps + register_steps

    def init(key: jax.Array, data: FitData, hyper: Hyper) -> FitState:
        k_params, k_train = jax.random.split(key)
        params = init_field(k_params)
        if motion is not None:  # the field's init is the plain model's (same key)
            params = {"field": params, "motion": motion_lib.init_params(num_slots, motion)}
        opt = make_optimizer(hyper, train_cfg, total_steps)
        return FitState(
            params=params, opt_state=opt.init(params), step=jnp.asarray(0, jnp.int32),
            key=k_train, center_mm=data.center_mm, half_extent_mm=data.half_extent_mm,
            kept_params=jax.tree.map(jnp.copy, params), kept_loss=jnp.asarray(jnp.inf, jnp.float32),
            kept_step=jnp.asarray(0, jnp.int32),
        )

    def mean_active(m: dict) -> tuple[jnp.ndarray, jnp.ndarray]:
        """``(mean loss over the active steps, number of active steps)`` of stacked step metrics."""
        n = m["active"].sum()
        return (m["loss"] * m["active"]).sum() / jnp.maximum(n, 1.0), n

    def epoch_order(data: FitData, key: jax.Array, epoch: jnp.ndarray) -> jnp.ndarray:
        """``[N]`` slot order of ``epoch``: a random permutation of the training slots, padding last.

        Computed once per epoch (not once per step): ``N`` keys and one sort per epoch.
        """
        k_epoch = jax.random.fold_in(key, epoch)
        slots = jnp.arange(num_slots)
        r = jax.vmap(lambda j: jax.random.uniform(jax.random.fold_in(k_epoch, j)))(slots)
        r = jnp.where(slots < data.num_slices, r, 2.0)  # padding slots sort last
        return jnp.argsort(r)

    def to_world(T: jnp.ndarray, u: jnp.ndarray, v: jnp.ndarray) -> jnp.ndarray:
        """Pixels ``(u, v)`` of frame(s) ``T [..., 4, 4]`` -> world mm ``[..., 3]``.

        Written as multiply-adds, not a dot: a dot would follow ``jax_default_matmul_precision``
        and under bf16/tf32 put ~0.1-0.4 mm of error on the coordinates themselves.
        """
        u = u.astype(jnp.float32)[..., None]
        v = v.astype(jnp.float32)[..., None]
        return T[..., :3, 0] * u + T[..., :3, 1] * v + T[..., :3, 3]

    def to_unit(params, data: FitData, world: jnp.ndarray, sid: jnp.ndarray) -> jnp.ndarray:
        """World mm ``[B, 3]`` of frames ``sid [B]`` -> [-1, 1]^3, breathing-corrected with motion."""
        if motion is not None:
            world = world - motion_lib.shift_mm(params["motion"], data.breath_mm[sid], sid)
        return normalise(world, data.center_mm, data.half_extent_mm)

    def slice_batch(data: FitData, sid: jnp.ndarray, key: jax.Array):
        """All (or the first ``pixels_per_slice`` tabled) pixels of slice ``sid``, one pose."""
        frame, label = data.frames[sid].reshape(-1), data.labels[sid].reshape(-1)
        if pixels_per_slice is None:
            pix, pw = jnp.arange(h * w), data.pixel_weight
        else:
            pix = data.pixel_table[:pixels_per_slice]
            pw = (jnp.arange(pixels_per_slice) < data.num_pixels).astype(jnp.float32)
        world = to_world(data.W_T_I[sid], pix % w, pix // w)
        world = off_plane(data.W_T_I[sid], world, key, train_cfg.slab_mm)
        sw = jnp.broadcast_to(data.semantic_weight[sid], pix.shape)
        return world, jnp.broadcast_to(sid, pix.shape), frame[pix], label[pix], pw, sw

    def pixel_batch(data: FitData, key: jax.Array, step: jnp.ndarray):
        """``batch_size`` pixels drawn uniformly over the training slices and the fan."""
        k = jax.random.fold_in(key, step)
        k1, k2 = jax.random.split(k)
        b = train_cfg.batch_size
        i = jnp.floor(jax.random.uniform(k1, (b,)) * data.num_slices).astype(jnp.int32)
        j = jnp.floor(jax.random.uniform(k2, (b,)) * data.num_pixels).astype(jnp.int32)
        i = jnp.minimum(i, data.num_slices - 1)
        j = jnp.minimum(j, data.num_pixels - 1)
        sid, pix = data.slice_table[i], data.pixel_table[j]
        v, u = pix // w, pix % w
        world = off_plane(data.W_T_I[sid], to_world(data.W_T_I[sid], u, v), jax.random.fold_in(k, 2),
                          train_cfg.slab_mm)
        return (world, sid, data.frames[sid, v, u], data.labels[sid, v, u], jnp.ones(b, jnp.float32),
                data.semantic_weight[sid])

    def update(state: FitState, data: FitData, hyper: Hyper, batch):
        """One Adam step on ``batch = (world mm, frame, intensity, label, pixel_weight, semantic_weight)``."""
        world, sid, it, lt, pw, sw = batch
        joint, field_on = True, True
        if motion is not None and warmup_steps:
            joint = state.step >= warmup_steps
            pw = pw * jnp.where(joint, 1.0, (data.breath_mm[sid] <= motion.reference_mm).astype(jnp.float32))
        if motion is not None and register_steps:
            field_on = (state.step < warmup_steps) | (state.step >= warmup_steps + register_steps)

        def loss_fn(params):
            ip, logits = apply(params, to_unit(params, data, world, sid))
            loss, parts = masked_loss(ip, logits, it, lt, pw, sw, hyper.semantic_lambda)
            if motion is not None:
                loss = loss + motion_lib.regulariser(params["motion"], hyper.motion_l2, hyper.motion_smooth)
                loss = loss + motion_lib.w_prior_penalty(params["motion"], motion)
            return loss, parts

        (loss, parts), grads = jax.value_and_grad(loss_fn, has_aux=True)(state.params)
        opt = make_optimizer(hyper, train_cfg, total_steps)
        updates, opt_state = opt.update(grads, state.opt_state, state.params)
        if motion is not None:  # the correction's own learning rate (0: frozen at zero)
            scale = hyper.motion_lr_scale * jnp.asarray(joint, jnp.float32)  # frozen in the warm-up
            on = jnp.asarray(field_on, jnp.float32)  # the field is frozen while frames register to it
            mot = jax.tree.map(lambda u: u * scale, updates["motion"])
            if motion.w_lr_scale != 1.0:
                mot = {**mot, "w": mot["w"] * motion.w_lr_scale}
            if motion.hold_axis is not None:  # w keeps its start along the held axis
                a = jnp.asarray(motion.hold_axis, jnp.float32)
                mot = {**mot, "w": mot["w"] - jnp.dot(mot["w"], a) * a}
            updates = {"field": jax.tree.map(lambda u: u * on, updates["field"]), "motion": mot}
        params = optax.apply_updates(state.params, updates)
        state = state.replace(params=params, opt_state=opt_state)
        if train_cfg.keep == "ema":
            # the running mean until it weighs a step less than the EMA would (n < 1 / (1 - decay)),
            # so the initial parameters never linger in the average, then the EMA itself
            n = state.kept_step.astype(jnp.float32)
            rate = jnp.maximum(1.0 - train_cfg.ema_decay, 1.0 / (n + 1.0))
            state = state.replace(kept_params=optax.incremental_update(params, state.kept_params, rate),
                                  kept_step=state.kept_step + 1)
        return state, {"loss": loss, **parts}

    def slice_step(state: FitState, data: FitData, hyper: Hyper, sid: jnp.ndarray, active: jnp.ndarray):
        """One slot of an epoch; a padding slot (``active`` False) leaves params and Adam untouched.

        ``lax.cond`` skips a padding slot's work in a single fit (held-out or exhale-rejected
        frames are padding: a quarter of the slots in the default job); under the cohort's
        ``vmap`` it becomes a select, exactly the masked update it replaces.
        """
        def skip(s):
            zero = jnp.zeros((), jnp.float32)
            return s, {"loss": zero, "mse": zero, "ce": zero}

        key = jax.random.fold_in(state.key, state.step)
        state, m = jax.lax.cond(active, lambda s: update(s, data, hyper, slice_batch(data, sid, key)), skip, state)
        return state.replace(step=state.step + 1), {**m, "active": active.astype(jnp.float32)}

    def pixel_step(state: FitState, data: FitData, hyper: Hyper):
        state, m = update(state, data, hyper, pixel_batch(data, state.key, state.step))
        return state.replace(step=state.step + 1), {**m, "active": jnp.ones((), jnp.float32)}

    def run_chunk(state: FitState, data: FitData, hyper: Hyper):
        """``steps_per_chunk`` steps in one scan; metrics averaged over active steps.

        Slice batches: an outer scan over the chunk's epochs draws each epoch's order once,
        an inner scan over its slots steps (a chunk always starts on an epoch boundary).
        """
        TRACE_COUNT["run_chunk"] += 1
        if train_cfg.batch == "slice":
            def epoch(s, _):
                order = epoch_order(data, s.key, s.step // num_slots)

                def slot(s, k):
                    return slice_step(s, data, hyper, data.slice_table[order[k]], k < data.num_slices)

                s, m = jax.lax.scan(slot, s, jnp.arange(num_slots))
                if train_cfg.keep == "best":
                    s = keep_if_best(s, *mean_active(m), first_comparable_step)
                return s, m

            state, m = jax.lax.scan(epoch, state, None, length=steps_per_chunk // num_slots)
            m = jax.tree.map(lambda x: x.reshape(-1), m)
        else:
            state, m = jax.lax.scan(lambda s, _: pixel_step(s, data, hyper), state, None, length=steps_per_chunk)
            if train_cfg.keep == "best":
                state = keep_if_best(state, *mean_active(m), first_comparable_step)
        n = jnp.maximum(m["active"].sum(), 1.0)
        out = {k: (v * m["active"]).sum() / n for k, v in m.items() if k != "active"}
        if train_cfg.keep == "last":
            state = state.replace(kept_params=state.params, kept_loss=out["loss"], kept_step=state.step)
        elif train_cfg.keep == "ema":
            state = state.replace(kept_loss=out["loss"])
        return state, {**out, "active_steps": m["active"].sum(), "kept_loss": state.kept_loss,
                       "kept_step": state.kept_step}

    return Fit(init, run_chunk, apply, total_steps, steps_per_chunk, samples_per_step, train_cfg.batch)
