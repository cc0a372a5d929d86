"""The host loop of a fit: compiled chunks, checkpoints, progress bar.

The device does all arithmetic inside :func:`~inrjax.inr.train.make_fit`'s
``run_chunk``; this loop only moves a scalar or two per chunk to the host. It saves and resumes
through whatever :class:`Checkpoints` store the caller passes (the job's is
:class:`inrjax.io.checkpoints.CheckpointStore`), so ``inr/`` does not depend on ``io/``.
"""

from __future__ import annotations

import functools
import time
from typing import Any, Protocol

import jax
import numpy as np
from tqdm.auto import tqdm

from inrjax.inr.data import FitData
from inrjax.inr.train import Fit, FitState, Hyper


class Checkpoints(Protocol):
    """What :func:`run_fit` needs of a checkpoint store.

    Attributes:
      every: save after every ``every``-th chunk (and always after the last).
      directory: where the checkpoints live (named in error messages).
    """

    every: int
    directory: Any

    def all_steps(self) -> list[int]:
        """The saved chunk indices, ascending."""

    def restore_latest(self, like: FitState) -> tuple[int, FitState, list[dict[str, float]]] | None:
        """``(chunk index, state in the structure of like, history so far)`` of the newest usable
        checkpoint, or None when there is none."""

    def save(self, step: int, state: FitState, history: list[dict[str, float]]) -> Any:
        """Save ``state`` and the per-chunk ``history`` as chunk index ``step``. The loop donates
        ``state``'s buffers to the next chunk: copy what is kept (e.g. ``jax.device_get``)."""


# The loss terms of the fit's two heads, as the chunk metrics name them.
HEAD_LOSSES = {"mse": "intensity", "ce": "label"}


class NonFiniteLossError(FloatingPointError):
    """A chunk of the fit ended with a NaN or infinite loss; the message names the chunk, the head
    and the last finite checkpoint (the state is not saved)."""


def check_finite_losses(metrics: dict[str, Any], chunk: int, num_chunks: int, steps_per_chunk: int,
                        checkpoints: Checkpoints | None) -> None:
    """Raise :class:`NonFiniteLossError` if a chunk's mean loss (``[]``, or ``[V]`` for a cohort) is
    not finite, naming the heads (intensity, label) whose loss is not."""
    total = np.atleast_1d(np.asarray(metrics["loss"], np.float64))
    if np.isfinite(total).all():
        return
    v = int(np.flatnonzero(~np.isfinite(total))[0])
    heads = [f"{head} ({key} = {np.atleast_1d(metrics[key])[v]})" for key, head in HEAD_LOSSES.items()
             if key in metrics and not np.isfinite(np.atleast_1d(metrics[key])[v])]
    what = " and ".join(heads) if heads else f"regulariser (total loss = {total[v]}, both heads finite)"
    who = f" of cohort member {v}" if total.size > 1 else ""
    steps = checkpoints.all_steps() if checkpoints is not None else []
    last = (f"the last finite checkpoint is chunk {steps[-1]} in {checkpoints.directory}" if steps else
            "no checkpoint was saved before it" if checkpoints is not None else "checkpoints are off")
    raise NonFiniteLossError(
        f"non-finite loss in chunk {chunk} of {num_chunks} (steps {(chunk - 1) * steps_per_chunk + 1}-"
        f"{chunk * steps_per_chunk}){who}: the {what} head loss is not finite; the fit is stopped and "
        f"this chunk is not saved; {last}. A lower train.lr or train.grad_clip_norm > 0 may help.")


@functools.lru_cache(maxsize=64)
def compiled(fit: Fit, cohort: bool):
    """``(init, run_chunk)`` jitted, vmapped over the leading volunteer axis for a cohort.

    Cached per ``(fit, cohort)``: a fresh ``jax.vmap`` wrapper per call would be a new function
    to ``jit`` and retrace and recompile the whole fit on every ``run_fit`` of the same ``Fit``
    (sequential volunteers, a resumed or repeated fit).
    """
    init, chunk = fit.init, fit.run_chunk
    if cohort:
        init, chunk = jax.vmap(init), jax.vmap(chunk)
    return jax.jit(init), jax.jit(chunk, donate_argnums=0)


def run_fit(
    fit: Fit,
    data: FitData,
    key: jax.Array,
    hyper: Hyper,
    *,
    cohort: bool = False,
    checkpoints: Checkpoints | None = None,
    progress: bool = True,
    stop_after_chunks: int | None = None,
    on_checkpoint=None,
    mesh=None,
) -> tuple[FitState, list[dict[str, Any]]]:
    """Run (or resume) a fit to the end.

    Args:
      fit: from :func:`~inrjax.inr.train.make_fit`.
      data: one sweep's :class:`FitData`, or a stacked cohort with ``cohort=True``.
      key: the fit's root key (``[V]`` keys for a cohort).
      hyper: continuous knobs (``[V]``-batched for a cohort).
      checkpoints: resume from and save to this store (None: no checkpoints).
      progress: draw a progress bar (epoch, loss, samples/s).
      stop_after_chunks: stop early after this many chunks in total (for tests).
      on_checkpoint: callback ``(chunk_index)`` after each save (for tests).
      mesh: a cohort only: a ``volunteer`` device mesh (:mod:`inrjax.inr.sharding`) to shard the
        volunteers over; the cohort is padded to a multiple of its size and unpadded on return.
    Returns:
      ``(state, history)``; ``history`` holds per-chunk mean metrics, with ``chunk``.
    Raises:
      NonFiniteLossError: a chunk's loss is NaN or infinite (that chunk is not saved).
    """
    init, chunk = compiled(fit, cohort)
    num_volunteers = None
    if mesh is not None:
        if not cohort:
            raise ValueError("run_fit: mesh= shards a cohort; pass cohort=True")
        from inrjax.inr import sharding

        num_volunteers = data.frames.shape[0]
        size = sharding.padded_size(num_volunteers, mesh)
        data, key, hyper = (sharding.shard_volunteers(sharding.pad_volunteers(t, size), mesh)
                            for t in (data, key, hyper))
    state = init(key, data, hyper)
    start, history = 0, []
    if checkpoints is not None:
        restored = checkpoints.restore_latest(state)
        if restored is not None:
            start, state, history = restored
            state = jax.device_put(state)
    num_slots = data.frames.shape[-3]
    end = fit.num_chunks if stop_after_chunks is None else min(fit.num_chunks, stop_after_chunks)
    bar = tqdm(total=fit.num_chunks, initial=start, disable=not progress, unit="chunk", dynamic_ncols=True)
    try:
        for c in range(start, end):
            t0 = time.perf_counter()
            state, m = chunk(state, data, hyper)
            m = jax.device_get(m)
            check_finite_losses(m, c + 1, fit.num_chunks, fit.steps_per_chunk, checkpoints)
            active_steps = float(np.sum(m.pop("active_steps")))
            m = {k: float(np.mean(v)) for k, v in m.items()}
            dt = time.perf_counter() - t0
            step = (c + 1) * fit.steps_per_chunk
            m.update(chunk=c + 1, step=step, seconds=dt)
            history.append(m)
            rate = active_steps * fit.samples_per_step / dt  # summed over volunteers
            m["samples_per_s"] = rate
            where = f"epoch {step // num_slots}" if fit.batch_kind == "slice" else f"step {step}"
            bar.set_postfix_str(f"{where} loss {m['loss']:.4f} {rate:,.0f} samples/s")
            bar.update(1)
            last = c + 1 == fit.num_chunks
            if checkpoints is not None and ((c + 1) % checkpoints.every == 0 or last):
                checkpoints.save(c + 1, state, history)
                if on_checkpoint is not None:
                    on_checkpoint(c + 1)
    finally:
        bar.close()
    if num_volunteers is not None:
        from inrjax.inr.sharding import unpad_volunteers

        state = unpad_volunteers(state, num_volunteers)
    return state, history

