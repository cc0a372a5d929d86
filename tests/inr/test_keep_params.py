"""``train.keep``: the fit returns the last, the lowest-loss epoch's, or the averaged parameters.

Each is checked against the trajectory of a ``keep="last"`` fit run one epoch (or step) per chunk
with the same seed: ``keep`` only chooses what is returned, it never changes the training.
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
from inrjax.inr.train import Hyper, TrainConfig, make_fit

TINY = ModelConfig(num_freqs=3, depth=2, width=32)
# lr 0.3 on a tiny net: the loss goes up as well as down, so the best epoch is not the last
SLICES = TrainConfig(batch="slice", epochs=12, lr=0.3)


def _sweep_data(num_frames=8, skip=()):
    sweep, _ = tube_sweep(num_frames=num_frames, length_mm=24.0, geometry=default_geometry(16, 16))
    mask = np.ones(num_frames, bool)
    mask[list(skip)] = False
    return sweep, make_fit_data(sweep, train_mask=mask)


def _trajectory(tc: TrainConfig, sweep, data, per_chunk: int, cohort: bool = False):
    """``(params after each chunk, mean loss of each chunk, final state)`` of a fit whose chunks
    are ``per_chunk`` steps (slice batches: rounded to whole epochs by ``make_fit``). ``cohort``:
    ``data`` is two stacked sweeps, fitted vmapped with keys 0 and 1; losses are ``[chunks, 2]``."""
    fit = make_fit(TINY, dataclasses.replace(tc, steps_per_chunk=per_chunk), sweep.num_frames, sweep.image_shape)
    init, chunk = compiled(fit, cohort)
    hyper, key = Hyper.from_config(tc), jax.random.PRNGKey(0)
    if cohort:
        hyper, key = jax.tree.map(lambda x: jnp.stack([x, x]), hyper), jnp.stack([key, jax.random.PRNGKey(1)])
    state = init(key, data, hyper)
    params, losses = [], []
    for _ in range(fit.num_chunks):
        state, m = chunk(state, data, hyper)
        params.append(jax.device_get(state.params))
        losses.append(np.asarray(m["loss"]))
    return params, np.asarray(losses), state


def _assert_trees_equal(a, b, **tol):
    jax.tree.map(lambda x, y: np.testing.assert_allclose(np.asarray(x), np.asarray(y), **tol), a, b)


def test_best_returns_the_lowest_loss_epoch_and_leaves_training_alone():
    sweep, data = _sweep_data(skip=(2, 5))  # padding slots: an epoch is 6 steps of 8 slots
    per_epoch, losses, last = _trajectory(SLICES, sweep, data, per_chunk=sweep.num_frames)
    best = int(np.argmin(losses))
    assert best != len(losses) - 1, losses  # else the test would not tell "best" from "last"
    # three epochs a chunk: the choice is made per epoch inside the compiled scan
    _, _, got = _trajectory(dataclasses.replace(SLICES, keep="best"), sweep, data, per_chunk=3 * sweep.num_frames)
    _assert_trees_equal(got.kept_params, per_epoch[best], rtol=1e-5, atol=1e-6)
    assert int(got.kept_step) == (best + 1) * sweep.num_frames
    assert float(got.kept_loss) == pytest.approx(losses[best], rel=1e-5)
    _assert_trees_equal(got.params, last.params, rtol=1e-5, atol=1e-6)
    _assert_trees_equal(last.kept_params, last.params, rtol=0, atol=0)  # keep="last"


def test_best_with_pixel_batches_compares_chunks():
    sweep, data = _sweep_data()
    tc = TrainConfig(batch="pixels", batch_size=64, steps=35, lr=0.1)
    per_chunk, losses, _ = _trajectory(tc, sweep, data, per_chunk=5)
    _, _, got = _trajectory(dataclasses.replace(tc, keep="best"), sweep, data, per_chunk=5)
    best = int(np.argmin(losses))
    assert best != len(losses) - 1, losses
    _assert_trees_equal(got.kept_params, per_chunk[best], rtol=1e-5, atol=1e-6)
    assert int(got.kept_step) == 5 * (best + 1)


def test_ema_is_the_moving_average_of_the_step_parameters():
    sweep, data = _sweep_data()
    tc = TrainConfig(batch="pixels", batch_size=64, steps=30, lr=1e-2)
    per_step, _, _ = _trajectory(tc, sweep, data, per_chunk=1)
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
    """Under ``vmap`` each volunteer keeps the parameters of its own best epoch."""
    (sweep, da), (_, db) = _sweep_data(skip=(5,)), _sweep_data(skip=(1, 4))
    data = stack_fit_data([da, db])
    tc = dataclasses.replace(SLICES, lr=0.1)  # best epochs 11 and 8 of 12
    per_epoch, losses, _ = _trajectory(tc, sweep, data, per_chunk=sweep.num_frames, cohort=True)
    best = np.argmin(losses, axis=0)
    assert best[0] != best[1] and (best < len(losses) - 1).all(), losses
    _, _, got = _trajectory(dataclasses.replace(tc, keep="best"), sweep, data, per_chunk=4 * sweep.num_frames,
                            cohort=True)
    for v in range(2):
        assert int(got.kept_step[v]) == (best[v] + 1) * sweep.num_frames
        _assert_trees_equal(jax.tree.map(lambda x: x[v], got.kept_params),
                            jax.tree.map(lambda x: x[v], per_epoch[best[v]]), rtol=1e-5, atol=1e-6)


def test_bad_keep_is_refused():
    with pytest.raises(ValueError, match="train.keep"):
        make_fit(TINY, TrainConfig(keep="final"), 5, (8, 8))
    with pytest.raises(ValueError, match="ema_decay"):
        make_fit(TINY, TrainConfig(keep="ema", ema_decay=1.0), 5, (8, 8))
