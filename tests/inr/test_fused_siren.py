"""The fused SIREN layer (Pallas, interpret mode on the CPU) against plain jnp and the Flax model."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from inrjax.inr.fused_apply import make_fused_apply
from inrjax.inr.fused_siren import sine_dense
from inrjax.inr.losses import masked_loss
from inrjax.inr.siren import ModelConfig, make_field

OMEGA0 = 30.0
N, K, F, BLOCK = 300, 64, 32, 64  # N is not a multiple of the block: the wrapper pads
BF16_ULP = 2.0**-8  # spacing of bfloat16 just above 1


def _layer(k: int = K, f: int = F):
    """A hidden SIREN layer's operands: x in [-1, 1] (a sine's output), Sitzmann's init."""
    kx, kw, kb, kg = jax.random.split(jax.random.PRNGKey(0), 4)
    x = jnp.sin(3.0 * jax.random.normal(kx, (N, k)))
    bound = math.sqrt(6.0 / k) / OMEGA0
    w = jax.random.uniform(kw, (k, f), jnp.float32, -bound, bound)
    b = jax.random.uniform(kb, (f,), jnp.float32, -1 / math.sqrt(k), 1 / math.sqrt(k))
    g = jax.random.normal(kg, (N, f))  # a cotangent for the VJP
    return x, w, b, g


def _reference(x, w, b, omega0=OMEGA0):
    """Plain jnp, in the operands' dtype (float32 or bfloat16, Flax's semantics for the latter)."""
    dt = x.dtype
    z = jnp.dot(x, w.astype(dt), precision="highest") + b.astype(dt)
    return jnp.sin(omega0 * z.astype(jnp.float32)).astype(dt)


def _value_and_vjp(fn, x, w, b, g):
    y, vjp = jax.vjp(fn, x, w, b)
    return (y, *vjp(g.astype(y.dtype)))


def _fused(x, w, b, omega0=OMEGA0):
    return sine_dense(x, w, b, omega0, block_rows=BLOCK, block_k=32, interpret=True)


def _rel_max(a, b) -> float:
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    return float(np.abs(a - b).max() / np.abs(b).max())


def test_sine_dense_float32_matches_jnp_values_and_gradients():
    x, w, b, g = _layer()
    got = _value_and_vjp(_fused, x, w, b, g)
    want = _value_and_vjp(_reference, x, w, b, g)
    assert got[0].shape == (N, F) and got[0].dtype == jnp.float32
    assert [a.shape for a in got[1:]] == [x.shape, w.shape, b.shape]
    # omega0 z reaches ~30 here, whose float32 spacing is 2e-6: sums in another order move the
    # sine by a few of those; 1e-5 of the largest value is that, a real bug is O(1)
    for name, a, r in zip(["h", "dx", "dw", "db"], got, want):
        assert _rel_max(a, r) < 1e-5, name


def test_sine_dense_bfloat16_matches_jnp_and_float32():
    x, w, b, g = _layer()
    xb = x.astype(jnp.bfloat16)
    got = _value_and_vjp(_fused, xb, w, b, g)
    assert got[0].dtype == jnp.bfloat16 and got[1].dtype == jnp.bfloat16
    assert got[2].dtype == jnp.float32 and got[3].dtype == jnp.float32  # params' dtype
    # 1) the same bf16 expression in jnp: both round z to bf16 at the same points, so the values
    #    agree to a bf16 spacing; its dw and db come from bf16 products and reductions (2^-9
    #    relative each, summed over 300 rows) where the kernel's accumulate in float32
    same = _value_and_vjp(_reference, xb, w, b, g)
    assert float(jnp.abs(got[0].astype(jnp.float32) - same[0].astype(jnp.float32)).max()) <= BF16_ULP
    for name, a, r in zip(["dx", "dw", "db"], got[1:], same[1:]):
        assert _rel_max(a, r) < 1e-2, name
    # 2) float32 math on the same (bf16-rounded) inputs: the kernel's z is rounded to bf16 (2^-9
    #    relative, twice: the product and the bias sum), so the sine's argument is off by up to
    #    omega0 |z| 2^-8, and the output rounds once more
    x32 = xb.astype(jnp.float32)
    exact = _value_and_vjp(_reference, x32, w.astype(jnp.bfloat16).astype(jnp.float32),
                           b.astype(jnp.bfloat16).astype(jnp.float32), g)
    z_max = float(jnp.abs(x32 @ w + b).max())
    bound = OMEGA0 * z_max * 2.0**-8 + BF16_ULP
    assert float(jnp.abs(got[0].astype(jnp.float32) - exact[0]).max()) <= bound
    # gradients: dz is stored in bf16 and its cosine carries the same phase error; 2 % of the largest
    for name, a, r in zip(["dx", "dw", "db"], got[1:], exact[1:]):
        assert _rel_max(a, r) < 2e-2, name


def test_sine_dense_tolerance_separates_a_wrong_frequency():
    """The float32 tolerance above fails a 1 % error in omega0: the tests can fail."""
    x, w, b, _ = _layer()
    assert _rel_max(_fused(x, w, b, OMEGA0 * 1.01), _reference(x, w, b)) > 1e-2


def _setup(dtype: str):
    cfg = ModelConfig(num_freqs=4, depth=3, width=64, dtype=dtype)
    init, apply = make_field(cfg)
    params = init(jax.random.PRNGKey(1))
    k = jax.random.split(jax.random.PRNGKey(2), 3)
    pts = jax.random.uniform(k[0], (N, 3), jnp.float32, -1.0, 1.0)
    it = jax.random.uniform(k[1], (N,), jnp.float32)
    lt = jax.random.randint(k[2], (N,), 0, cfg.num_classes)
    ones = jnp.ones(N, jnp.float32)

    def loss_of(fn):
        return lambda p: masked_loss(*fn(p, pts), it, lt, ones, ones)[0]

    fused = make_fused_apply(cfg, block_rows=BLOCK, block_k=32, interpret=True)
    return cfg, params, pts, apply, fused, loss_of


# float32: the same ops in another grouping (1e-5 of each leaf's largest entry). bfloat16: the
# forward rounds as Flax does (a bf16 spacing); Flax's backward rounds dW and the bias sums to
# bf16 (bf16 reductions over 300 points) where the fused path accumulates in float32: 3 %.
@pytest.mark.parametrize("dtype,value_tol,grad_rtol", [("float32", 1e-6, 1e-5), ("bfloat16", BF16_ULP, 3e-2)])
def test_fused_apply_matches_flax_model(dtype, value_tol, grad_rtol):
    cfg, params, pts, apply, fused, loss_of = _setup(dtype)
    want_i, want_l = jax.jit(apply)(params, pts)
    got_i, got_l = jax.jit(fused)(params, pts)
    assert got_i.shape == (N,) and got_l.shape == (N, cfg.num_classes)
    assert got_i.dtype == jnp.float32 and got_l.dtype == jnp.float32
    assert float(jnp.abs(got_i - want_i).max()) <= value_tol
    assert float(jnp.abs(got_l - want_l).max()) <= value_tol
    # the outputs are not trivially equal: a different parameter draw moves them far more
    other = make_field(cfg)[0](jax.random.PRNGKey(9))
    assert float(jnp.abs(jax.jit(fused)(other, pts)[1] - want_l).max()) > 10 * value_tol

    want_g = jax.jit(jax.grad(loss_of(apply)))(params)
    got_g = jax.jit(jax.grad(loss_of(fused)))(params)
    assert jax.tree.structure(got_g) == jax.tree.structure(want_g)
    errs = jax.tree.map(_rel_max, got_g, want_g)
    assert all(e < grad_rtol for e in jax.tree.leaves(errs)), errs
    assert all(a.dtype == jnp.float32 for a in jax.tree.leaves(got_g))


def test_fused_apply_runs_hidden_layers_as_pallas_kernels():
    """One forward kernel per hidden layer; the gradient adds one backward kernel each and no
    second forward (the custom VJP recomputes z inside the backward kernel)."""
    cfg, params, _, _, fused, loss_of = _setup("float32")
    hidden = cfg.depth - 1
    count = lambda f, *a: str(jax.make_jaxpr(f)(*a)).count("pallas_call")  # noqa: E731
    assert count(fused, params, jnp.zeros((N, 3))) == hidden
    assert count(jax.grad(loss_of(fused)), params) == 2 * hidden


def test_sine_dense_rejects_bad_shapes_naming_them():
    x, w, b, _ = _layer()
    with pytest.raises(ValueError, match=r"x \(300, 64\), w \(32, 32\)"):
        sine_dense(x, w[:32], b, OMEGA0, interpret=True)
    with pytest.raises(ValueError, match=r"b \(16,\)"):
        sine_dense(x, w, b[:16], OMEGA0, interpret=True)
    with pytest.raises(ValueError, match="F = 24 must be a power of two"):
        sine_dense(x, w[:, :24], b[:24], OMEGA0, interpret=True)
    with pytest.raises(ValueError, match="block_rows = 48"):
        sine_dense(x, w, b, OMEGA0, block_rows=48, interpret=True)
