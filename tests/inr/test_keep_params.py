"""``train.keep``: the fit returns the last, the lowest-loss epoch's, or the averaged parameters.

The selection (:func:`~inrjax.inr.train.keep_if_best`) is tested on hand-built sequences of losses
and parameters, with exact answers. The fits are checked against the trajectory of a
``keep="last"`` fit run one epoch (or chunk) per chunk with the same seed: ``keep`` only chooses
what is returned, it never changes the training. No assertion depends on where one processor's
float trajectory goes: where a fit must have a best epoch that is not its last, the fit is made to
diverge on purpose (a NaN learning rate from a given chunk on, see :func:`_trajectory`).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from inrjax.data.synthetic import default_geometry, tube_sweep
from inrjax.inr.data import make_fit_data, stack_fit_data
from inrjax.inr.loop import compiled
from inrjax.inr.siren import ModelConfig
from inrjax.inr.keep import keep_if_best
from inrjax.inr.train import FitState, Hyper, TrainConfig, make_fit

TINY = ModelConfig(num_freqs=3, depth=2, width=32)
SLICES = TrainConfig(batch="slice", epochs=12, lr=1e-2)

# Two fits of the same steps and seed, compiled with different chunk lengths, on one machine:
# bitwise equal here (a resumed fit relies on that too); the tolerance only allows for a compiler
# that rounds a differently-shaped scan differently by an ulp or so.
SAME_STEPS = dict(rtol=1e-5, atol=1e-6)


# ---- the selection itself, on constructed sequences ------------------------------------------

STEPS_PER_EPOCH = 8


def _params(i: float) -> dict:
    """A parameter tree that tells epoch ``i`` apart in every leaf."""
    return {"a": jnp.full((3,), i, jnp.float32), "b": {"c": jnp.full((2, 2), -i, jnp.float32)},
            "d": jnp.asarray(10 * i, jnp.float32)}


def _start(params: dict) -> FitState:
    """A state as ``make_fit``'s ``init`` leaves it: nothing kept yet (loss inf, step 0)."""
    zero = jnp.zeros((), jnp.int32)
    return FitState(params=params, opt_state=(), step=zero, key=jnp.zeros(2, jnp.uint32),
                    center_mm=jnp.zeros(3), half_extent_mm=jnp.ones(3),
                    kept_params=jax.tree.map(jnp.copy, params), kept_loss=jnp.asarray(jnp.inf, jnp.float32),
                    kept_step=zero)


def _select(losses, active, first_comparable_step: int, offset: float = 0.0):
    """Run :func:`keep_if_best` after each of ``len(losses)`` epochs of ``STEPS_PER_EPOCH`` steps,
    epoch ``e`` ending with parameters ``_params(offset + e + 1)``, inside one jitted ``lax.scan``
    as ``run_chunk`` does. Returns ``(final state, kept_step after each epoch)``."""
    losses, active = jnp.asarray(losses, jnp.float32), jnp.asarray(active, jnp.float32)
    epochs = jnp.arange(1, losses.shape[-1] + 1, dtype=jnp.float32)

    def run(losses, active, offset):
        def epoch(s, x):
            e, loss, n = x
            s = s.replace(params=_params(offset + e), step=(e * STEPS_PER_EPOCH).astype(jnp.int32))
            s = keep_if_best(s, loss, n, first_comparable_step)
            return s, s.kept_step

        return jax.lax.scan(epoch, _start(_params(offset)), (epochs, losses, active))

    if losses.ndim == 2:  # a cohort: one row of losses per volunteer
        run = jax.vmap(run)
    return jax.jit(run)(losses, active, jnp.asarray(offset, jnp.float32))


def _assert_kept(state: FitState, epoch: int | None, loss: float, offset: float = 0.0):
    """``state`` keeps the parameters, loss and step of ``epoch`` (0-based; None: nothing kept)."""
    want = _params(offset) if epoch is None else _params(offset + epoch + 1)
    jax.tree.map(np.testing.assert_array_equal, state.kept_params, want)
    assert float(state.kept_loss) == loss
    assert int(state.kept_step) == (0 if epoch is None else (epoch + 1) * STEPS_PER_EPOCH)


# epoch:      0    1    2    3    4    5    6    7     8       9
LOSSES = [0.1, 5.0, 3.0, 4.0, 3.0, 1.0, 2.0, 9.0, np.nan, 2.5]
ACTIVE = [6, 6, 6, 6, 6, 0, 6, 6, 6, 6]
# epoch 0 ends at step 8 = first_comparable_step (a warm-up epoch): not compared, however low;
# epoch 1 is the first kept, epoch 2 beats it; the rise (3) and the tie (4) keep epoch 2 (strictly
# lower only: the earlier epoch stays); epoch 5 had no active step (its 1.0 is no mean); epoch 6
# beats epoch 2; the spike (7), the NaN (8) and 2.5 (9) keep epoch 6
KEPT_AFTER = [0, 2, 3, 3, 3, 3, 7, 7, 7, 7]  # kept_step / STEPS_PER_EPOCH after each epoch


def test_keep_if_best_takes_the_strictly_lowest_comparable_active_epoch():
    state, kept_steps = _select(LOSSES, ACTIVE, first_comparable_step=STEPS_PER_EPOCH)
    np.testing.assert_array_equal(kept_steps, np.asarray(KEPT_AFTER) * STEPS_PER_EPOCH)
    _assert_kept(state, 6, 2.0)
    # nothing comparable yet: the initial parameters, loss inf and step 0 stay
    state, _ = _select(LOSSES, ACTIVE, first_comparable_step=len(LOSSES) * STEPS_PER_EPOCH)
    _assert_kept(state, None, np.inf)
    # everything comparable: epoch 0's 0.1 is never beaten
    state, kept_steps = _select(LOSSES, ACTIVE, first_comparable_step=0)
    np.testing.assert_array_equal(kept_steps, np.full(len(LOSSES), STEPS_PER_EPOCH))
    _assert_kept(state, 0, np.float32(0.1))


def test_keep_if_best_never_takes_a_nan_or_an_inactive_epoch():
    state, kept_steps = _select([np.nan, np.nan, 7.0, np.nan], [6, 6, 6, 6], first_comparable_step=0)
    np.testing.assert_array_equal(kept_steps, [0, 0, 3 * STEPS_PER_EPOCH, 3 * STEPS_PER_EPOCH])
    _assert_kept(state, 2, 7.0)
    state, _ = _select([np.nan, 1.0, 2.0], [6, 0, 0], first_comparable_step=0)
    _assert_kept(state, None, np.inf)


def test_keep_if_best_decides_per_volunteer_under_vmap():
    """Two volunteers, constructed to have different best epochs: each keeps its own."""
    other = [3.0, 2.0, 1.0, 4.0, 5.0, 0.5, 6.0, 0.9, 8.0, 9.0]  # best: epoch 7 (5 is inactive)
    other_active = [6, 6, 6, 6, 6, 0, 6, 4, 6, 6]
    state, kept_steps = _select([LOSSES, other], [ACTIVE, other_active], first_comparable_step=STEPS_PER_EPOCH,
                                offset=[0.0, 100.0])
    np.testing.assert_array_equal(kept_steps[0], np.asarray(KEPT_AFTER) * STEPS_PER_EPOCH)
    np.testing.assert_array_equal(kept_steps[1], np.asarray([0, 2, 3, 3, 3, 3, 3, 8, 8, 8]) * STEPS_PER_EPOCH)
    _assert_kept(jax.tree.map(lambda x: x[0], state), 6, 2.0)
    _assert_kept(jax.tree.map(lambda x: x[1], state), 7, np.float32(0.9), offset=100.0)


# ---- whole fits ------------------------------------------------------------------------------


def _sweep_data(num_frames=8, skip=()):
    sweep, _ = tube_sweep(num_frames=num_frames, length_mm=24.0, geometry=default_geometry(16, 16))
    mask = np.ones(num_frames, bool)
    mask[list(skip)] = False
    return sweep, make_fit_data(sweep, train_mask=mask)


def _trajectory(tc: TrainConfig, sweep, data, per_chunk: int, cohort: bool = False, diverge_at=None):
    """``(params after each chunk, mean loss of each chunk, final state)`` of a fit whose chunks
    are ``per_chunk`` steps (slice batches: rounded to whole epochs by ``make_fit``). ``cohort``:
    ``data`` is two stacked sweeps, fitted vmapped with keys 0 and 1; losses are ``[chunks, 2]``.

    ``diverge_at``: the step (per volunteer for a cohort; None: never) from which every chunk runs
    with learning rate NaN. The first such step makes every parameter NaN (NaN times any Adam
    direction is NaN), so every later loss is NaN, and so is the mean of every epoch (chunk) from
    there on, since each has more than one active step: a diverged fit, on any processor.
    """
    fit = make_fit(TINY, dataclasses.replace(tc, steps_per_chunk=per_chunk), sweep.num_frames, sweep.image_shape)
    init, chunk = compiled(fit, cohort)
    hyper, key = Hyper.from_config(tc), jax.random.PRNGKey(0)
    if cohort:
        hyper, key = jax.tree.map(lambda x: jnp.stack([x, x]), hyper), jnp.stack([key, jax.random.PRNGKey(1)])
    diverge_at = np.broadcast_to(np.asarray(np.inf if diverge_at is None else diverge_at, float), hyper.lr.shape)
    finite = diverge_at[np.isfinite(diverge_at)]
    assert np.all(finite % fit.steps_per_chunk == 0), "diverge on a chunk boundary"
    state = init(key, data, hyper)
    params, losses = [], []
    for i in range(fit.num_chunks):
        lr = np.where(i * fit.steps_per_chunk >= diverge_at, np.nan, np.asarray(hyper.lr))
        state, m = chunk(state, data, hyper.replace(lr=jnp.asarray(lr, jnp.float32)))
        params.append(jax.device_get(state.params))
        losses.append(np.asarray(m["loss"]))
    return params, np.asarray(losses), state


def _assert_trees_equal(a, b, **tol):
    jax.tree.map(lambda x, y: np.testing.assert_allclose(np.asarray(x), np.asarray(y), **tol), a, b)


def _assert_is_the_best(kept_params, kept_loss, kept_step, per_chunk_params, losses, steps_per_chunk: int):
    """The kept parameters are those after chunk ``kept_step / steps_per_chunk - 1`` of the
    reference, and that chunk's loss is the reference's lowest, to :data:`SAME_STEPS` (two chunks
    whose losses are that close are both right). Whatever the trajectory: no epoch is assumed."""
    assert int(kept_step) % steps_per_chunk == 0 and int(kept_step) > 0, int(kept_step)
    k = int(kept_step) // steps_per_chunk - 1
    lowest = np.nanmin(losses)
    assert losses[k] <= lowest + SAME_STEPS["rtol"] * abs(lowest) + SAME_STEPS["atol"], (k, losses)
    assert float(kept_loss) == pytest.approx(losses[k], rel=SAME_STEPS["rtol"])
    _assert_trees_equal(kept_params, per_chunk_params[k], **SAME_STEPS)
    return k


def test_best_returns_the_lowest_loss_epoch_and_leaves_training_alone():
    sweep, data = _sweep_data(skip=(2, 5))  # padding slots: an epoch is 6 steps of 8 slots
    n = sweep.num_frames
    diverge = 9 * n  # the last three epochs are NaN, so the best epoch is one of the first nine
    per_epoch, losses, last = _trajectory(SLICES, sweep, data, per_chunk=n, diverge_at=diverge)
    assert np.isfinite(losses[:9]).all() and np.isnan(losses[9:]).all(), losses
    # three epochs a chunk: the choice is made per epoch inside the compiled scan
    got_params, _, got = _trajectory(dataclasses.replace(SLICES, keep="best"), sweep, data, per_chunk=3 * n,
                                     diverge_at=diverge)
    k = _assert_is_the_best(got.kept_params, got.kept_loss, got.kept_step, per_epoch, losses, n)
    assert k < 9
    for j, p in enumerate(got_params):  # keep="best" trains exactly as keep="last"
        _assert_trees_equal(p, per_epoch[3 * j + 2], **SAME_STEPS)


def test_best_with_pixel_batches_compares_chunks():
    sweep, data = _sweep_data()
    tc = TrainConfig(batch="pixels", batch_size=64, steps=35, lr=0.1)
    per_chunk, losses, _ = _trajectory(tc, sweep, data, per_chunk=5, diverge_at=30)  # the last chunk: NaN
    assert np.isfinite(losses[:-1]).all() and np.isnan(losses[-1]), losses
    _, _, got = _trajectory(dataclasses.replace(tc, keep="best"), sweep, data, per_chunk=5, diverge_at=30)
    assert _assert_is_the_best(got.kept_params, got.kept_loss, got.kept_step, per_chunk, losses, 5) < 6


def test_ema_is_the_moving_average_of_the_step_parameters():
    sweep, data = _sweep_data()
    tc = TrainConfig(batch="pixels", batch_size=64, steps=30, lr=1e-2)
    per_step, _, last = _trajectory(tc, sweep, data, per_chunk=1)
    _assert_trees_equal(last.kept_params, last.params, rtol=0, atol=0)  # keep="last"
    assert int(last.kept_step) == tc.steps
    fit = make_fit(TINY, tc, sweep.num_frames, sweep.image_shape)
    d = 0.8  # a running mean over the first 5 steps (1 / (n + 1) >= 0.2), then the EMA
    want = jax.device_get(fit.init(jax.random.PRNGKey(0), data, Hyper.from_config(tc)).params)
    for n, p in enumerate(per_step):
        r = max(1 - d, 1 / (n + 1))
        want = jax.tree.map(lambda e, x, r=r: (1 - r) * e + r * x, want, p)
    mean5 = jax.tree.map(lambda *xs: sum(xs) / 5, *per_step[:5])
    _, _, got = _trajectory(dataclasses.replace(tc, keep="ema", ema_decay=d), sweep, data, per_chunk=10)
    _assert_trees_equal(got.kept_params, want, rtol=1e-4, atol=1e-6)
    assert int(got.kept_step) == tc.steps
    _, _, five = _trajectory(dataclasses.replace(tc, steps=5, keep="ema", ema_decay=d), sweep, data, per_chunk=5)
    _assert_trees_equal(five.kept_params, mean5, rtol=1e-4, atol=1e-6)  # the init weighs nothing


def test_ema_skips_padding_slots():
    """Padding slots are no-ops: the average moves once per training slice (6 of the 8 slots)."""
    sweep, data = _sweep_data(skip=(1, 6))
    tc = dataclasses.replace(SLICES, epochs=3, lr=1e-2, keep="ema", ema_decay=0.5)
    _, _, got = _trajectory(tc, sweep, data, per_chunk=sweep.num_frames)
    assert int(got.kept_step) == 3 * (sweep.num_frames - 2)
    # decay 0.5 over 18 updates: the average is nearly the last parameters, but not exactly
    diff = max(float(np.abs(np.asarray(a) - np.asarray(b)).max())
               for a, b in zip(jax.tree.leaves(got.kept_params), jax.tree.leaves(got.params)))
    assert 0 < diff < 0.05


def test_cohort_keeps_each_volunteers_own_best():
    """Under ``vmap`` each volunteer keeps the parameters of its own best epoch.

    Built so the two answers differ on any processor: volunteer 0 diverges after four epochs
    (its best is one of them), volunteer 1 from its first step (it never has a finite epoch
    loss, so it keeps its initial parameters, loss inf, step 0). A decision shared across the
    cohort (volunteer 0's, either's or both's) would give one of them the other's answer."""
    (sweep, da), (_, db) = _sweep_data(skip=(5,)), _sweep_data(skip=(1, 4))
    data = stack_fit_data([da, db])
    n = sweep.num_frames
    tc = SLICES
    per_epoch, losses, _ = _trajectory(tc, sweep, data, per_chunk=n, cohort=True, diverge_at=[4 * n, 0])
    assert np.isfinite(losses[:4, 0]).all() and np.isnan(losses[4:, 0]).all() and np.isnan(losses[:, 1]).all()
    best = dataclasses.replace(tc, keep="best")
    _, _, got = _trajectory(best, sweep, data, per_chunk=4 * n, cohort=True, diverge_at=[4 * n, 0])
    k = _assert_is_the_best(jax.tree.map(lambda x: x[0], got.kept_params), got.kept_loss[0], got.kept_step[0],
                            [jax.tree.map(lambda x: x[0], p) for p in per_epoch], losses[:, 0], n)
    assert k < 4
    assert int(got.kept_step[1]) == 0 and float(got.kept_loss[1]) == np.inf
    init, _ = compiled(make_fit(TINY, best, n, sweep.image_shape), True)
    hyper = jax.tree.map(lambda x: jnp.stack([x, x]), Hyper.from_config(tc))
    start = init(jnp.stack([jax.random.PRNGKey(0), jax.random.PRNGKey(1)]), data, hyper)
    _assert_trees_equal(jax.tree.map(lambda x: x[1], got.kept_params),
                        jax.tree.map(lambda x: x[1], start.params), rtol=0, atol=0)


def test_bad_keep_is_refused():
    with pytest.raises(ValueError, match="train.keep"):
        make_fit(TINY, TrainConfig(keep="final"), 5, (8, 8))
    with pytest.raises(ValueError, match="ema_decay"):
        make_fit(TINY, TrainConfig(keep="ema", ema_decay=1.0), 5, (8, 8))
