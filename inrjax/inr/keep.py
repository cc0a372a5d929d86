"""Which parameters a fit returns (``TrainConfig.keep``), as pure functions on the fit's state.

The policy only chooses what lands in ``FitState.kept_params`` / ``kept_loss`` / ``kept_step``;
it never changes the training itself (``params``, the optimiser state, the draws).

- ``"last"``: the final step's parameters (the paper).
- ``"best"``: those at the end of the epoch with the lowest mean training loss (pixel batches: the
  chunk's). The paper network's loss spikes every few tens of epochs on long schedules and a fit
  can end inside one (docs/bench-history.md, 2026-12-15, 0ad4b95); this returns the parameters from before it.
- ``"ema"``: an exponential moving average of the parameters over the active steps, started as
  a running mean so the initial parameters carry no weight.

Each function is elementwise in the fit, so ``jax.vmap`` over a cohort decides per volunteer.
The fit calls :func:`keep_after_step` after every optimiser step, :func:`keep_after_epoch` at the
end of every epoch (pixel batches: of every chunk) and :func:`keep_after_chunk` at the end of
every chunk.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import jax
import jax.numpy as jnp
import optax

if TYPE_CHECKING:
    from inrjax.inr.train import FitState

KEEP_POLICIES = ("last", "best", "ema")


def mean_active(m: dict) -> tuple[jnp.ndarray, jnp.ndarray]:
    """``(mean loss over the active steps, number of active steps)`` of stacked step metrics
    ``{"loss": [S], "active": [S]}`` (``active`` 1 or 0)."""
    n = m["active"].sum()
    return (m["loss"] * m["active"]).sum() / jnp.maximum(n, 1.0), n


def keep_if_best(state: FitState, loss: jnp.ndarray, active_steps: jnp.ndarray,
                 first_comparable_step: int) -> FitState:
    """``keep="best"``: take ``state.params`` if ``loss`` (the mean over the epoch or chunk just
    ended, ``active_steps`` of them) beats the kept one.

    Taken only if strictly lower (a tie keeps the earlier epoch; a NaN loss is never taken), if the
    epoch had an active step, and if ``state.step > first_comparable_step`` (the motion
    schedule's warm-up and registration phases are over).
    """
    better = (active_steps > 0) & (state.step > first_comparable_step) & (loss < state.kept_loss)
    kept = jax.tree.map(lambda k, p: jnp.where(better, p, k), state.kept_params, state.params)
    return state.replace(kept_params=kept, kept_loss=jnp.where(better, loss, state.kept_loss),
                         kept_step=jnp.where(better, state.step, state.kept_step))


def average_in(state: FitState, ema_decay: float) -> FitState:
    """``keep="ema"``: fold ``state.params`` (just updated) into the average ``kept_params``.

    The running mean until it weighs a step less than the EMA would (``n < 1 / (1 - decay)``,
    ``n = kept_step`` steps averaged so far), so the initial parameters never linger in the
    average, then the EMA itself; ``kept_step`` counts the step.
    """
    n = state.kept_step.astype(jnp.float32)
    rate = jnp.maximum(1.0 - ema_decay, 1.0 / (n + 1.0))
    return state.replace(kept_params=optax.incremental_update(state.params, state.kept_params, rate),
                         kept_step=state.kept_step + 1)


def keep_after_step(state: FitState, policy: str, ema_decay: float) -> FitState:
    """After one (active) optimiser step: ``"ema"`` averages the new parameters in."""
    return average_in(state, ema_decay) if policy == "ema" else state


def keep_after_epoch(state: FitState, step_metrics: dict, policy: str, first_comparable_step: int) -> FitState:
    """After an epoch (pixel batches: a chunk) with stacked ``step_metrics`` (:func:`mean_active`):
    ``"best"`` keeps the parameters if the epoch's mean loss is the lowest so far."""
    if policy == "best":
        return keep_if_best(state, *mean_active(step_metrics), first_comparable_step)
    return state


def keep_after_chunk(state: FitState, chunk_loss: jnp.ndarray, policy: str) -> FitState:
    """After a chunk whose mean loss over its active steps is ``chunk_loss`` (``[]``): ``"last"``
    keeps the current parameters and step, ``"ema"`` reports the chunk's loss as ``kept_loss``;
    ``"best"`` already chose at the epochs' ends."""
    if policy == "last":
        return state.replace(kept_params=state.params, kept_loss=chunk_loss, kept_step=state.step)
    if policy == "ema":
        return state.replace(kept_loss=chunk_loss)
    return state
