"""What one optimiser step of a fit trains on, and how a chunk of steps is scanned.

Two batch kinds (``TrainConfig.batch``):

- ``slice`` (the paper's schedule): one step = all pixels (or the in-fan ones) of one training
  slice; an epoch visits every training slice once in a random order. An epoch has one step per
  *slot* of :class:`~inrjax.inr.data.FitData` (``N``, padded); the slots past ``num_slices``
  (held-out, exhale-rejected or cohort padding) are padding steps that train nothing.
- ``pixels``: one step = ``batch_size`` pixels drawn uniformly over all training slices and the
  fan.

Keys: step ``s`` draws from ``fold_in(key, s)``, an epoch's order from
``fold_in(fold_in(key, epoch), slot)``, with ``key`` the fit's root (``FitState.key``), so no key is
reused and a resumed fit draws exactly what an uninterrupted one would.
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Literal, NamedTuple

import jax
import jax.numpy as jnp

from inrjax.inr.data import FitData


class Batch(NamedTuple):
    """One step's ``B`` samples.

    Attributes:
      world: ``[B, 3]`` float32, sample points in world mm (on, or within the slab around, their
        frame's plane).
      sid: ``[B]`` int32, the frame (slot of :class:`FitData`) each sample comes from.
      intensity: ``[B]`` float32, the frame's intensity at the pixel.
      label: ``[B]`` int32, its label.
      pixel_weight: ``[B]`` float32, the sample's weight in the loss (0: outside the fan).
      semantic_weight: ``[B]`` float32, the frame's label-loss weight (QC).
    """

    world: jnp.ndarray
    sid: jnp.ndarray
    intensity: jnp.ndarray
    label: jnp.ndarray
    pixel_weight: jnp.ndarray
    semantic_weight: jnp.ndarray


def to_world(T: jnp.ndarray, u: jnp.ndarray, v: jnp.ndarray) -> jnp.ndarray:
    """Pixels ``(u, v)`` (column, row) of frame(s) ``T [..., 4, 4]`` -> world mm ``[..., 3]``.

    Written as multiply-adds, not a dot: a dot would follow ``jax_default_matmul_precision``
    and under bf16/tf32 put ~0.1-0.4 mm of error on the coordinates themselves.
    """
    u = u.astype(jnp.float32)[..., None]
    v = v.astype(jnp.float32)[..., None]
    return T[..., :3, 0] * u + T[..., :3, 1] * v + T[..., :3, 3]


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


@dataclasses.dataclass(frozen=True)
class Batching:
    """The static batch plan of a fit (build it with :meth:`plan`).

    Attributes:
      kind: ``"slice"`` or ``"pixels"``.
      num_slots: ``N``, padded frames of the :class:`FitData`.
      image_shape: ``(H, W)`` pixels.
      total_steps: optimiser steps of the whole fit (slice batches: padding steps included).
      steps_per_chunk: steps per compiled chunk (slice batches: whole epochs).
      samples_per_step: ``B``, samples each (active) step evaluates.
      batch_size: ``kind="pixels"``: pixels per step.
      pixels_per_slice: ``kind="slice"``: evaluate only the first this-many entries of
        ``FitData.pixel_table`` (the in-fan pixels); ``None``: every pixel of the slice.
      slab_mm: thickness (mm) of the slab a frame's samples are spread over (0: on the plane).
    """

    kind: Literal["slice", "pixels"]
    num_slots: int
    image_shape: tuple[int, int]
    total_steps: int
    steps_per_chunk: int
    samples_per_step: int
    batch_size: int
    pixels_per_slice: int | None
    slab_mm: float

    @classmethod
    def plan(cls, train_cfg, num_slots: int, image_shape: tuple[int, int],
             pixels_per_slice: int | None = None) -> "Batching":
        """The plan of ``train_cfg`` (a :class:`~inrjax.inr.train.TrainConfig`) for ``num_slots``
        frames of ``image_shape``; slice batches round ``steps_per_chunk`` down to whole epochs
        that divide ``epochs``. Raises ValueError for a ``pixels_per_slice`` outside ``(0, H*W]``
        or pixel-batch ``steps`` that are not a multiple of ``steps_per_chunk``."""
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
                raise ValueError(f"train.steps={train_cfg.steps} is not a multiple of "
                                 f"steps_per_chunk={steps_per_chunk}")
            total_steps = train_cfg.steps
            samples_per_step = train_cfg.batch_size
        else:
            raise ValueError(f"train.batch must be 'slice' or 'pixels', got {train_cfg.batch!r}")
        return cls(kind=train_cfg.batch, num_slots=num_slots, image_shape=(h, w), total_steps=total_steps,
                   steps_per_chunk=steps_per_chunk, samples_per_step=samples_per_step,
                   batch_size=train_cfg.batch_size, pixels_per_slice=pixels_per_slice, slab_mm=train_cfg.slab_mm)

    def epoch_order(self, data: FitData, key: jax.Array, epoch: jnp.ndarray) -> jnp.ndarray:
        """``[N]`` slot order of ``epoch``: a random permutation of the training slots, padding last.

        Computed once per epoch (not once per step): ``N`` keys and one sort per epoch.
        """
        k_epoch = jax.random.fold_in(key, epoch)
        slots = jnp.arange(self.num_slots)
        r = jax.vmap(lambda j: jax.random.uniform(jax.random.fold_in(k_epoch, j)))(slots)
        r = jnp.where(slots < data.num_slices, r, 2.0)  # padding slots sort last
        return jnp.argsort(r)

    def slice_batch(self, data: FitData, sid: jnp.ndarray, key: jax.Array) -> Batch:
        """All (or the first ``pixels_per_slice`` tabled) pixels of slice ``sid``, one pose."""
        h, w = self.image_shape
        frame, label = data.frames[sid].reshape(-1), data.labels[sid].reshape(-1)
        if self.pixels_per_slice is None:
            pix, pw = jnp.arange(h * w), data.pixel_weight
        else:
            pix = data.pixel_table[:self.pixels_per_slice]
            pw = (jnp.arange(self.pixels_per_slice) < data.num_pixels).astype(jnp.float32)
        world = to_world(data.W_T_I[sid], pix % w, pix // w)
        world = off_plane(data.W_T_I[sid], world, key, self.slab_mm)
        sw = jnp.broadcast_to(data.semantic_weight[sid], pix.shape)
        return Batch(world, jnp.broadcast_to(sid, pix.shape), frame[pix], label[pix], pw, sw)

    def pixel_batch(self, data: FitData, key: jax.Array, step: jnp.ndarray) -> Batch:
        """``batch_size`` pixels of step ``step`` drawn uniformly over the training slices and the fan."""
        w = self.image_shape[1]
        k = jax.random.fold_in(key, step)
        k1, k2 = jax.random.split(k)
        b = self.batch_size
        i = jnp.floor(jax.random.uniform(k1, (b,)) * data.num_slices).astype(jnp.int32)
        j = jnp.floor(jax.random.uniform(k2, (b,)) * data.num_pixels).astype(jnp.int32)
        i = jnp.minimum(i, data.num_slices - 1)
        j = jnp.minimum(j, data.num_pixels - 1)
        sid, pix = data.slice_table[i], data.pixel_table[j]
        v, u = pix // w, pix % w
        world = off_plane(data.W_T_I[sid], to_world(data.W_T_I[sid], u, v), jax.random.fold_in(k, 2), self.slab_mm)
        return Batch(world, sid, data.frames[sid, v, u], data.labels[sid, v, u], jnp.ones(b, jnp.float32),
                     data.semantic_weight[sid])

    def scan_chunk(self, state, data: FitData, train_step: Callable, end_of_epoch: Callable):
        """Run ``steps_per_chunk`` steps from ``state`` (a :class:`~inrjax.inr.train.FitState`).

        Args:
          train_step: ``(state, Batch) -> (state, metrics)``, one optimiser step (``state.step``
            not yet advanced); metrics ``{"loss", "mse", "ce"}``, ``[]`` float32 each (a padding
            step reports zeros).
          end_of_epoch: ``(state, stacked step metrics) -> state``, called after every epoch of
            slice batches, and once after the chunk of pixel batches.
        Returns:
          ``(state, metrics)``: ``state.step`` advanced by ``steps_per_chunk``; metrics stacked
          ``[steps_per_chunk]`` per step, with ``active`` (1: trained, 0: a padding step).

        Slice batches: an outer scan over the chunk's epochs draws each epoch's order once, an
        inner scan over its slots steps (a chunk always starts on an epoch boundary).
        """
        if self.kind == "slice":
            def epoch(s, _):
                order = self.epoch_order(data, s.key, s.step // self.num_slots)

                def slot(s, k):
                    return self._slice_step(s, data, train_step, data.slice_table[order[k]], k < data.num_slices)

                s, m = jax.lax.scan(slot, s, jnp.arange(self.num_slots))
                return end_of_epoch(s, m), m

            state, m = jax.lax.scan(epoch, state, None, length=self.steps_per_chunk // self.num_slots)
            return state, jax.tree.map(lambda x: x.reshape(-1), m)

        def pixel_step(s, _):
            s, m = train_step(s, self.pixel_batch(data, s.key, s.step))
            return s.replace(step=s.step + 1), {**m, "active": jnp.ones((), jnp.float32)}

        state, m = jax.lax.scan(pixel_step, state, None, length=self.steps_per_chunk)
        return end_of_epoch(state, m), m

    def _slice_step(self, state, data: FitData, train_step: Callable, sid: jnp.ndarray, active: jnp.ndarray):
        """One slot of an epoch; a padding slot (``active`` False) leaves params and Adam untouched.

        ``lax.cond`` skips a padding slot's work in a single fit (held-out or exhale-rejected
        frames are padding: a quarter of the slots in the default job); under the cohort's
        ``vmap`` it becomes a select, exactly the masked update it replaces.
        """
        def skip(s):
            zero = jnp.zeros((), jnp.float32)
            return s, {"loss": zero, "mse": zero, "ce": zero}

        key = jax.random.fold_in(state.key, state.step)
        state, m = jax.lax.cond(active, lambda s: train_step(s, self.slice_batch(data, sid, key)), skip, state)
        return state.replace(step=state.step + 1), {**m, "active": active.astype(jnp.float32)}
