"""Loss against hand-worked values; SIREN initialisation as Sitzmann specifies."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from inrjax.inr.losses import masked_loss
from inrjax.inr.siren import ModelConfig, flops_per_point, make_field


def test_masked_loss_hand_values():
    ip = jnp.array([0.5, 0.0, 1.0, 0.2])
    it = jnp.array([0.0, 0.0, 0.0, 0.2])
    logits = jnp.log(jnp.array([[0.5, 0.5], [0.9, 0.1], [0.2, 0.8], [0.25, 0.75]]))
    lt = jnp.array([0, 0, 1, 0])
    pw = jnp.array([1.0, 1.0, 1.0, 0.0])  # last point padded
    sw = jnp.array([1.0, 1.0, 0.0, 1.0])  # third point's slice failed QC
    loss, parts = masked_loss(ip, logits, it, lt, pw, sw)
    mse = (0.25 + 0.0 + 1.0) / 3
    ce = (-np.log(0.5) - np.log(0.9)) / 2
    np.testing.assert_allclose(parts["mse"], mse, rtol=1e-6)
    np.testing.assert_allclose(parts["ce"], ce, rtol=1e-5)
    np.testing.assert_allclose(loss, mse + ce, rtol=1e-5)


def test_semantic_weight_zero_drops_only_label_loss():
    ip, it = jnp.array([0.3, 0.7]), jnp.array([0.0, 1.0])
    logits, lt = jnp.zeros((2, 2)), jnp.array([0, 1])
    loss, parts = masked_loss(ip, logits, it, lt, jnp.ones(2), jnp.zeros(2))
    assert float(parts["ce"]) == 0.0
    np.testing.assert_allclose(loss, parts["mse"])
    assert float(parts["mse"]) > 0


def test_siren_init_and_shapes():
    cfg = ModelConfig(num_freqs=10, depth=6, width=256, num_classes=3)
    init, apply = make_field(cfg)
    params = init(jax.random.PRNGKey(0))
    k0 = params["SineLayer_0"]["Dense_0"]["kernel"]
    k1 = params["SineLayer_1"]["Dense_0"]["kernel"]
    assert k0.shape == (63, 256) and k1.shape == (256, 256)
    assert float(jnp.abs(k0).max()) <= 1.0 / 63 + 1e-7  # first layer U(-1/n, 1/n)
    bound = np.sqrt(6 / 256) / 30.0
    assert float(jnp.abs(k1).max()) <= bound + 1e-7 and float(jnp.abs(k1).max()) > 0.9 * bound
    intensity, logits = apply(params, jnp.zeros((5, 3)))
    assert intensity.shape == (5,) and logits.shape == (5, 3)
    # Sitzmann: hidden pre-activations ~ N(0, 1) -> activations arcsine-distributed (var 1/2).
    x = jax.random.uniform(jax.random.PRNGKey(1), (4096, 3), minval=-1, maxval=1)
    from inrjax.inr.siren import Field

    _, inter = Field(cfg).apply({"params": params}, x[0], capture_intermediates=True)
    acts = jax.vmap(lambda p: Field(cfg).apply({"params": params}, p, capture_intermediates=True)[1]
                    ["intermediates"]["SineLayer_4"]["__call__"][0])(x)
    assert 0.35 < float(jnp.var(acts)) < 0.65


def test_flops_per_point_paper_model():
    # 63*256 + 5*256*256 + 256*3 multiply-adds, x2.
    assert flops_per_point(ModelConfig()) == 2 * (63 * 256 + 5 * 256 * 256 + 256 * 3)
