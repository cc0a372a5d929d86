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
from typing import Callable, Literal, NamedTuple

import flax.struct
import jax
import jax.numpy as jnp
import optax

from inrjax.inr.data import FitData
from inrjax.inr.losses import masked_loss
from inrjax.inr.siren import ModelConfig, make_field

# Python-side count of how often run_chunk was traced (tests assert it compiles once).
TRACE_COUNT = {"run_chunk": 0}


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """Static schedule of a fit.

    Attributes:
      batch: ``"slice"`` (paper: one slice per step) or ``"pixels"``.
      batch_size: pixels per step for ``batch="pixels"``.
      epochs: passes over the training slices for ``batch="slice"``.
      steps: optimiser steps for ``batch="pixels"``.
      steps_per_chunk: steps per compiled scan (``batch="slice"``: rounded to whole epochs).
      lr: Adam learning rate (paper: 1e-3); can be overridden per fit by ``Hyper.lr``.
      lr_final_factor: cosine decay from ``lr`` to ``lr * lr_final_factor`` (1 = constant).
      semantic_lambda: weight of the cross-entropy term (paper: 1).
      checkpoint_every: checkpoint after this many chunks.
    """

    batch: Literal["slice", "pixels"] = "pixels"
    batch_size: int = 4096
    epochs: int = 1000
    steps: int = 2000
    steps_per_chunk: int = 100
    lr: float = 1e-3
    lr_final_factor: float = 1.0
    semantic_lambda: float = 1.0
    checkpoint_every: int = 1


@flax.struct.dataclass
class Hyper:
    """Continuous knobs, traced, so they can be vmapped over (STYLE habit 3)."""

    lr: jnp.ndarray
    semantic_lambda: jnp.ndarray

    @classmethod
    def from_config(cls, cfg: TrainConfig) -> "Hyper":
        return cls(lr=jnp.asarray(cfg.lr, jnp.float32), semantic_lambda=jnp.asarray(cfg.semantic_lambda, jnp.float32))


@flax.struct.dataclass
class FitState:
    """Everything a fit needs to continue: checkpointed whole.

    Attributes:
      params: Flax params of :class:`~inrjax.inr.siren.Field`.
      opt_state: optax state.
      step: ``[]`` int32, optimiser steps scheduled so far (padding steps included).
      key: the fit's root PRNG key (raw uint32 ``[2]``).
      center_mm, half_extent_mm: ``[3]`` normalisation, world mm <-> [-1, 1]^3.
    """

    params: dict
    opt_state: optax.OptState
    step: jnp.ndarray
    key: jnp.ndarray
    center_mm: jnp.ndarray
    half_extent_mm: jnp.ndarray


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

    return optax.chain(optax.scale_by_adam(), optax.scale_by_schedule(scale))


def make_fit(model_cfg: ModelConfig, train_cfg: TrainConfig, num_slots: int, image_shape: tuple[int, int]) -> Fit:
    """Build the pure functions of one fit.

    Args:
      model_cfg: the network.
      train_cfg: the schedule.
      num_slots: padded number of frames N of the :class:`FitData` (static).
      image_shape: ``(H, W)``.
    """
    init_params, apply = make_field(model_cfg)
    h, w = image_shape
    if train_cfg.batch == "slice":
        epochs_per_chunk = max(1, train_cfg.steps_per_chunk // num_slots)
        while train_cfg.epochs % epochs_per_chunk:
            epochs_per_chunk -= 1
        steps_per_chunk = epochs_per_chunk * num_slots
        total_steps = train_cfg.epochs * num_slots
        samples_per_step = h * w
    elif train_cfg.batch == "pixels":
        steps_per_chunk = min(train_cfg.steps_per_chunk, train_cfg.steps)
        if train_cfg.steps % steps_per_chunk:
            raise ValueError(f"train.steps={train_cfg.steps} is not a multiple of steps_per_chunk={steps_per_chunk}")
        total_steps = train_cfg.steps
        samples_per_step = train_cfg.batch_size
    else:
        raise ValueError(f"train.batch must be 'slice' or 'pixels', got {train_cfg.batch!r}")

    def init(key: jax.Array, data: FitData, hyper: Hyper) -> FitState:
        k_params, k_train = jax.random.split(key)
        params = init_params(k_params)
        opt = make_optimizer(hyper, train_cfg, total_steps)
        return FitState(
            params=params, opt_state=opt.init(params), step=jnp.asarray(0, jnp.int32),
            key=k_train, center_mm=data.center_mm, half_extent_mm=data.half_extent_mm,
        )

    def batch_indices(data: FitData, key: jax.Array, step: jnp.ndarray):
        """``(slice_ids [B], pixel_ids [B], pixel_weight [B], active [])`` for ``step``."""
        if train_cfg.batch == "slice":
            epoch, slot = step // num_slots, step % num_slots
            k_epoch = jax.random.fold_in(key, epoch)
            slots = jnp.arange(num_slots)
            r = jax.vmap(lambda j: jax.random.uniform(jax.random.fold_in(k_epoch, j)))(slots)
            r = jnp.where(slots < data.num_slices, r, 2.0)  # padding slots sort last
            order = jnp.argsort(r)
            active = slot < data.num_slices
            sid = data.slice_table[order[slot]]
            pix = jnp.arange(h * w)
            return jnp.full(h * w, sid), pix, data.pixel_weight, active
        k = jax.random.fold_in(key, step)
        k1, k2 = jax.random.split(k)
        b = train_cfg.batch_size
        i = jnp.floor(jax.random.uniform(k1, (b,)) * data.num_slices).astype(jnp.int32)
        j = jnp.floor(jax.random.uniform(k2, (b,)) * data.num_pixels).astype(jnp.int32)
        i = jnp.minimum(i, data.num_slices - 1)
        j = jnp.minimum(j, data.num_pixels - 1)
        return data.slice_table[i], data.pixel_table[j], jnp.ones(b, jnp.float32), jnp.asarray(True)

    def gather(data: FitData, sid, pix):
        v, u = pix // w, pix % w
        uv1 = jnp.stack([u, v, jnp.zeros_like(u), jnp.ones_like(u)], -1).astype(jnp.float32)
        world = jnp.einsum("bij,bj->bi", data.W_T_I[sid], uv1)[:, :3]
        p = normalise(world, data.center_mm, data.half_extent_mm)
        return p, data.frames[sid, v, u], data.labels[sid, v, u], data.semantic_weight[sid]

    def train_step(state: FitState, data: FitData, hyper: Hyper):
        sid, pix, pw, active = batch_indices(data, state.key, state.step)
        p, it, lt, sw = gather(data, sid, pix)

        def loss_fn(params):
            ip, logits = apply(params, p)
            return masked_loss(ip, logits, it, lt, pw, sw, hyper.semantic_lambda)

        (loss, parts), grads = jax.value_and_grad(loss_fn, has_aux=True)(state.params)
        opt = make_optimizer(hyper, train_cfg, total_steps)
        updates, opt_state = opt.update(grads, state.opt_state, state.params)
        params = optax.apply_updates(state.params, updates)
        keep = lambda new, old: jax.tree.map(lambda a, b: jnp.where(active, a, b), new, old)  # noqa: E731
        state = state.replace(
            params=keep(params, state.params), opt_state=keep(opt_state, state.opt_state), step=state.step + 1
        )
        metrics = {"loss": loss, **parts, "active": active.astype(jnp.float32)}
        return state, metrics

    def run_chunk(state: FitState, data: FitData, hyper: Hyper):
        """``steps_per_chunk`` steps in one scan; metrics averaged over active steps."""
        TRACE_COUNT["run_chunk"] += 1
        state, m = jax.lax.scan(lambda s, _: train_step(s, data, hyper), state, None, length=steps_per_chunk)
        n = jnp.maximum(m["active"].sum(), 1.0)
        out = {k: (v * m["active"]).sum() / n for k, v in m.items() if k != "active"}
        return state, {**out, "active_steps": m["active"].sum()}

    return Fit(init, run_chunk, apply, total_steps, steps_per_chunk, samples_per_step, train_cfg.batch)
