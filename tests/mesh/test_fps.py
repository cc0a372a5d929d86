"""Farthest-point sampling: a subset with the max-min spacing property, jit-able and vmap-able."""

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.distance import cdist, pdist

from inrjax.mesh import MeshingError, farthest_point_sampling, fps_numpy


NPAD, K = 128, 12  # one shape, one compile for every example


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**16), n=st.integers(K, NPAD))
def test_max_min_property(seed, n):
    pts = np.random.default_rng(seed).normal(size=(n, 3)) * [10.0, 3.0, 1.0]
    padded = np.zeros((NPAD, 3), np.float32)
    padded[:n] = pts
    idx, sp = farthest_point_sampling(jnp.asarray(padded), K, mask=jnp.arange(NPAD) < n)
    idx, sp = np.asarray(idx), np.asarray(sp)
    assert len(np.unique(idx)) == K and idx.min() >= 0 and idx.max() < n  # a subset of real points
    sel = pts[idx]
    min_pair = pdist(sel).min()
    cover = cdist(pts, sel).min(axis=1).max()
    # Greedy FPS: every point is within the set's smallest pairwise distance of the set.
    assert cover <= min_pair + 1e-4  # 1e-4 mm: float32 on the device
    # Each new point was the farthest: spacings are non-increasing, the last is the min pair.
    assert (np.diff(sp[1:]) <= 1e-4).all()
    np.testing.assert_allclose(sp[-1], min_pair, rtol=1e-4)


def test_hand_worked_line():
    pts = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [10, 0, 0], [4, 0, 0]])
    np.testing.assert_array_equal(fps_numpy(pts, 3), [0, 3, 4])  # 0, then 10 away, then 4 (6 from 10)


def test_mask_never_takes_padding_and_repeats_when_exhausted():
    pts = jnp.array([[0.0, 0, 0], [100, 0, 0], [1, 0, 0], [2, 0, 0]])
    mask = jnp.array([True, False, True, True])
    idx, sp = farthest_point_sampling(pts, 4, mask=mask)
    idx = np.asarray(idx)
    assert 1 not in idx
    assert set(idx[:3]) == {0, 2, 3} and float(sp[3]) == 0.0


def test_compiles_once_and_vmaps():
    @jax.jit
    @chex.assert_max_traces(n=1)
    def run(p):
        return farthest_point_sampling(p, 5)[0]

    key = jax.random.PRNGKey(0)
    for i in range(3):
        run(jax.random.normal(jax.random.fold_in(key, i), (50, 3)))
    batch = jax.random.normal(key, (4, 50, 3))
    out = jax.vmap(lambda p: farthest_point_sampling(p, 5)[0])(batch)
    for b in range(4):
        np.testing.assert_array_equal(out[b], farthest_point_sampling(batch[b], 5)[0])


def test_bad_k():
    with pytest.raises(MeshingError, match="k"):
        fps_numpy(np.zeros((3, 3)), 4)
