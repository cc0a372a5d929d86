"""train.micro_batches: the step's loss and gradient as a sum over micro-batches equal the one-batch ones
to float rounding, for any split (the last micro-batch padded), and a fit with them trains."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from inrjax.inr import micro_batch
from inrjax.inr.losses import masked_loss, point_losses
from inrjax.inr.siren import ModelConfig, make_field


@pytest.mark.parametrize("k", [2, 4, 7])
def test_micro_batch_loss_and_gradient_equal_the_whole_batch(k):
    init, apply = make_field(ModelConfig(num_freqs=4, depth=3, width=32))
    params = init(jax.random.PRNGKey(0))
    rng = np.random.default_rng(1)
    b = 1000
    world = jnp.asarray(rng.uniform(-1, 1, (b, 3)), jnp.float32)
    it = jnp.asarray(rng.uniform(0, 1, b), jnp.float32)
    lt = jnp.asarray(rng.integers(0, 2, b), jnp.int32)
    pw = jnp.asarray(rng.uniform(0, 1, b) < 0.8, jnp.float32)  # some points out of the fan
    sw = jnp.asarray(rng.uniform(0, 1, b) < 0.5, jnp.float32)  # some slices failed QC
    sid = jnp.zeros(b, jnp.int32)

    def whole(p):
        ip, logits = apply(p, world)
        return masked_loss(ip, logits, it, lt, pw, sw, 0.7)

    (loss1, parts1), g1 = jax.value_and_grad(whole, has_aux=True)(params)
    terms = lambda p, w_, s_, i_, l_: point_losses(*apply(p, w_), i_, l_)  # noqa: E731
    (loss_k, parts_k), gk = micro_batch.value_and_grad(terms, params, (world, sid, it, lt, pw, sw), k, 0.7)
    # float32 sums of ~1000 terms in another order: relative rounding ~1e-6, bounded here by 1e-5
    np.testing.assert_allclose(loss_k, loss1, rtol=1e-5)
    np.testing.assert_allclose(parts_k["mse"], parts1["mse"], rtol=1e-5)
    np.testing.assert_allclose(parts_k["ce"], parts1["ce"], rtol=1e-5)
    for a, c in zip(jax.tree.leaves(gk), jax.tree.leaves(g1)):
        scale = float(jnp.abs(c).max()) + 1e-12
        np.testing.assert_allclose(np.asarray(a), np.asarray(c), atol=1e-5 * scale, rtol=1e-4)


def test_a_fit_with_micro_batches_trains():
    from inrjax.app import config as config_lib
    from inrjax.app.fit import build_fit
    from inrjax.data.source import load_data
    from inrjax.inr.data import make_fit_data
    from inrjax.inr.train import Hyper

    cfg = config_lib.compose_typed(["data=synthetic", "breathing=none", "debug=tiny", "train.micro_batches=4"])
    sweep, _ = load_data(cfg.data)
    data = make_fit_data(sweep)
    fit = build_fit(cfg, sweep, data, None)
    hyper = Hyper.from_config(cfg.train)
    state = fit.init(jax.random.PRNGKey(0), data, hyper)
    losses = []
    for _ in range(fit.num_chunks):
        state, m = jax.jit(fit.run_chunk)(state, data, hyper)
        losses.append(float(m["loss"]))
    assert np.isfinite(losses).all() and losses[-1] < 0.7 * losses[0], losses
