"""Positional encoding: hand values, shape, identity, bounded."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from inrjax.inr.encoding import encoded_dim, positional_encoding


def test_hand_values():
    p = jnp.array([0.5, -0.25, 1.0])
    out = np.asarray(positional_encoding(p, num_freqs=2))
    assert out.shape == (encoded_dim(2),) == (15,)
    np.testing.assert_allclose(out[:3], p)
    # frequency-major: sin(pi p), sin(2 pi p), then cos(pi p), cos(2 pi p)
    np.testing.assert_allclose(out[3:6], np.sin(np.pi * np.asarray(p)), atol=1e-6)
    np.testing.assert_allclose(out[6:9], np.sin(2 * np.pi * np.asarray(p)), atol=1e-6)
    np.testing.assert_allclose(out[9:12], np.cos(np.pi * np.asarray(p)), atol=1e-6)
    np.testing.assert_allclose(out[12:15], np.cos(2 * np.pi * np.asarray(p)), atol=1e-6)


def test_identity_and_paper_width():
    p = jnp.array([0.1, 0.2, 0.3])
    np.testing.assert_array_equal(positional_encoding(p, 0), p)
    assert encoded_dim(10) == 63 and encoded_dim(10, include_input=False) == 60


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=3, max_size=3))
def test_bounded_and_sin_cos_pairs(xyz):
    out = np.asarray(positional_encoding(jnp.array(xyz, jnp.float32), 4, include_input=False))
    assert np.all(np.abs(out) <= 1.0 + 1e-6)
    s, c = out[:12], out[12:]
    np.testing.assert_allclose(s**2 + c**2, 1.0, atol=1e-5)
