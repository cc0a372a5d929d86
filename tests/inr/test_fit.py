"""The fit: one compile, learning happens, cohort = separate fits, analytic-truth recovery."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest

from inrjax.data.synthetic import default_geometry, tube_sweep
from inrjax.inr import train as train_lib
from inrjax.inr.batching import off_plane
from inrjax.inr.data import make_fit_data, stack_fit_data
from inrjax.inr.loop import run_fit
from inrjax.inr.siren import ModelConfig
from inrjax.inr.train import Hyper, TrainConfig, make_fit

TINY = ModelConfig(num_freqs=3, depth=2, width=32)


def _sweeps():
    a, _ = tube_sweep(num_frames=10, length_mm=30.0, geometry=default_geometry(20, 20))
    b, _ = tube_sweep(num_frames=7, length_mm=21.0, geometry=default_geometry(20, 20), start_y_mm=5.0,
                      breathing_mm=3.0)
    return a, b


@pytest.mark.parametrize("batch,slab_mm", [("pixels", 0.0), ("slice", 0.0), ("pixels", 3.0), ("slice", 3.0)])
def test_compiles_once_and_learns(batch, slab_mm):
    sweep, _ = _sweeps()
    data = make_fit_data(sweep)
    tc = TrainConfig(batch=batch, batch_size=256, steps=60, epochs=6, steps_per_chunk=20, slab_mm=slab_mm)
    fit = make_fit(TINY, tc, sweep.num_frames, sweep.image_shape)
    before = train_lib.TRACE_COUNT["run_chunk"]
    state, hist = run_fit(fit, data, jax.random.PRNGKey(0), Hyper.from_config(tc), progress=False)
    assert train_lib.TRACE_COUNT["run_chunk"] - before == 1
    assert len(hist) == fit.num_chunks >= 3
    assert hist[-1]["loss"] < 0.5 * hist[0]["loss"]
    if batch == "slice":
        # Adam stepped once per training slice per epoch; padding steps are no-ops.
        assert int(state.opt_state[0].count) == tc.epochs * sweep.num_frames
        assert int(state.step) == fit.total_steps


def test_bfloat16_model_learns_with_float32_master_weights():
    """``inr.dtype=bfloat16`` (the GPU's fast precision): bf16 matmuls, float32 Adam state."""
    import dataclasses

    sweep, _ = _sweeps()
    data = make_fit_data(sweep)
    tc = TrainConfig(batch="pixels", batch_size=256, steps=60, steps_per_chunk=20)
    losses = {}
    for dtype in ("float32", "bfloat16"):
        fit = make_fit(dataclasses.replace(TINY, dtype=dtype), tc, sweep.num_frames, sweep.image_shape)
        state, hist = run_fit(fit, data, jax.random.PRNGKey(0), Hyper.from_config(tc), progress=False)
        assert all(x.dtype == jnp.float32 for x in jax.tree_util.tree_leaves(state.params))
        assert hist[-1]["loss"] < 0.5 * hist[0]["loss"]
        losses[dtype] = hist[-1]["loss"]
    assert losses["bfloat16"] < 1.5 * losses["float32"], losses
    # the hidden matmuls really run in bf16 (the first layer and the sines' arguments stay f32)
    from inrjax.inr.siren import make_field

    init, apply = make_field(dataclasses.replace(TINY, dtype="bfloat16"))
    jaxpr = str(jax.make_jaxpr(apply)(init(jax.random.PRNGKey(0)), jnp.zeros((4, 3))))
    assert "bf16[4,32]" in jaxpr


@pytest.mark.parametrize("batch", ["pixels", "slice"])
def test_cohort_equals_separate_fits(batch):
    a, b = _sweeps()
    train_b = np.ones(b.num_frames, bool)
    train_b[2] = False
    da, db = make_fit_data(a), make_fit_data(b, train_mask=train_b)
    tc = TrainConfig(batch=batch, batch_size=128, steps=20, epochs=2, steps_per_chunk=10)
    keys = [jax.random.fold_in(jax.random.PRNGKey(3), v) for v in range(2)]
    hyper = Hyper.from_config(tc)
    singles = []
    for d, k, s in ((da, keys[0], a), (db, keys[1], b)):
        # a single fit sees its data padded to the cohort's frame count as well as unpadded
        fit = make_fit(TINY, tc, s.num_frames, s.image_shape)
        st, _ = run_fit(fit, d, k, hyper, progress=False)
        singles.append(st.params)
    cohort = stack_fit_data([da, db])
    fit = make_fit(TINY, tc, cohort.frames.shape[1], a.image_shape)
    hyper_v = jax.tree.map(lambda x: jnp.stack([x, x]), hyper)
    st, hist = run_fit(fit, cohort, jnp.stack(keys), hyper_v, cohort=True, progress=False)
    for v in range(2):
        got = jax.tree.map(lambda x: x[v], st.params)
        jax.tree.map(lambda x, y: np.testing.assert_allclose(x, y, rtol=2e-4, atol=2e-5), got, singles[v])


def test_off_plane_offsets_lie_along_the_normal_within_the_slab():
    sweep, _ = tube_sweep(num_frames=5, length_mm=20.0, geometry=default_geometry(20, 20))
    T = jnp.asarray(sweep.W_T_I, jnp.float32)
    T = T.at[:, :3, 2].multiply(7.0)  # a calibration that scales the out-of-plane column
    world = jnp.asarray(np.random.default_rng(0).normal(size=(5, 4000, 3)) * 30, jnp.float32)
    moved = off_plane(T[:, None], world, jax.random.PRNGKey(1), 4.0)
    d = np.asarray(moved - world, np.float64)
    normal = np.asarray(sweep.W_T_I[:, :3, 2])[:, None, :]  # unit: the tube sweep's frames are rigid
    e = (d * normal).sum(-1)
    np.testing.assert_allclose(np.linalg.norm(d - e[..., None] * normal, axis=-1), 0.0, atol=1e-4)
    assert np.abs(e).max() <= 2.0 + 1e-5
    assert abs(e.mean()) < 0.05 and np.std(e) == pytest.approx(4.0 / np.sqrt(12.0), rel=0.03)  # uniform
    assert off_plane(T[:, None], world, jax.random.PRNGKey(1), 0.0) is world


def test_bad_schedule_is_refused():
    with pytest.raises(ValueError, match="multiple of steps_per_chunk"):
        make_fit(TINY, TrainConfig(steps=25, steps_per_chunk=10), 5, (8, 8))
    with pytest.raises(ValueError, match="train.batch"):
        make_fit(TINY, TrainConfig(batch="rays"), 5, (8, 8))


def _optimizer_updates(cfg: TrainConfig, params, grads) -> list:
    """The updates of ``make_optimizer`` (lr 1e-2, decay over 10 steps) fed ``grads`` in turn."""
    hyper = Hyper(lr=jnp.asarray(1e-2), semantic_lambda=jnp.asarray(1.0))
    opt = train_lib.make_optimizer(hyper, cfg, decay_steps=10)
    state, out = opt.init(params), []
    for g in grads:
        u, state = opt.update(g, state, params)
        out.append(u)
    return out


def test_adam_eps_reaches_adam():
    """Adam's first step is ``-lr g / (|g| + eps)`` per coordinate (bias-corrected moments are g and
    g^2): for |g| = eps it is half the step of a large gradient, with the default 1e-8 nearly
    the whole step."""
    params = {"w": jnp.zeros(2)}
    g = {"w": jnp.array([1e-6, -3.0])}

    def first_update(cfg):
        return np.asarray(_optimizer_updates(cfg, params, [g])[0]["w"])

    for eps in (1e-6, 1e-8):
        want = -1e-2 * np.asarray(g["w"]) / (np.abs(np.asarray(g["w"])) + eps)
        np.testing.assert_allclose(first_update(TrainConfig(adam_eps=eps)), want, rtol=1e-5)
    np.testing.assert_allclose(first_update(TrainConfig(adam_eps=1e-6))[0], -0.5e-2, rtol=1e-5)


def test_grad_clip_norm_clips_before_adam():
    """With ``grad_clip_norm = c`` Adam sees every gradient rescaled to global norm <= c: two steps,
    a unit gradient then a ~1000x one, give the updates of the unclipped optimiser fed the
    rescaled gradients; off (0), the optimiser is the plain chain, state and updates alike."""
    params = {"w": jnp.zeros(3), "b": jnp.zeros(2)}
    g1 = {"w": jnp.array([0.6, 0.0, 0.0]), "b": jnp.array([0.0, 0.8])}  # norm 1
    g2 = {"w": jnp.array([-800.0, 0.0, 600.0]), "b": jnp.array([600.0, 0.0])}  # norm 1166, shares w[0] with g1
    clipped = _optimizer_updates(TrainConfig(grad_clip_norm=2.0), params, [g1, g2])
    by_hand = _optimizer_updates(TrainConfig(), params,
                                 [g1, jax.tree.map(lambda x: x * 2.0 / optax.global_norm(g2), g2)])
    plain = _optimizer_updates(TrainConfig(), params, [g1, g2])
    for a, b in zip(clipped, by_hand):
        jax.tree.map(lambda x, y: np.testing.assert_allclose(x, y, rtol=1e-6, atol=1e-9), a, b)
    assert not np.allclose(clipped[1]["w"], plain[1]["w"])  # the clip changed the second step
    # off: the chain of every run before the option, so old checkpoints still load
    hyper = Hyper(lr=jnp.asarray(1e-2), semantic_lambda=jnp.asarray(1.0))
    off = train_lib.make_optimizer(hyper, TrainConfig(grad_clip_norm=0.0), 10)
    before = optax.chain(optax.scale_by_adam(), optax.scale_by_schedule(lambda count: -1e-2))
    assert jax.tree.structure(off.init(params)) == jax.tree.structure(before.init(params))
