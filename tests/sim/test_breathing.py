"""Breathing: Lujan form, period and amplitude, variation, breath holds, anatomy motion."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from sim import breathing as br

FIXED = br.BreathingConfig(period_s=(4.0, 4.0), amplitude_mm=(8.0, 8.0), n_exp=(2.0, 2.0), period_cv=0.0,
                           amplitude_cv=0.0, ap_fraction=(0.5, 0.5), cc_per_ap=(0.75, 0.75), phase=(0.0, 0.0))


@jax.jit
def trace(params, t):
    f = lambda tt: (br.skin_offset_mm(params, tt), br.anatomy_offset_mm(params, tt), br.button(params, tt))  # noqa: E731
    return jax.vmap(f)(t)


def test_configured_period_and_amplitude():
    p = br.sample_breathing(jax.random.PRNGKey(0), FIXED)
    t = jnp.arange(0.0, 20.0, 0.01)
    s, _, _ = trace(p, t)
    s = np.asarray(s)
    assert s.max() == pytest.approx(8.0, abs=1e-3)  # amplitude b at inhale
    assert s.min() == pytest.approx(0.0, abs=1e-6)  # 0 at exhale
    # Periodic with tau = 4 s: s(t + tau) = s(t).
    np.testing.assert_allclose(s[400:], s[:-400], atol=1e-3)
    # Inhale peaks at mid-cycle, 4 s apart.
    peaks = np.flatnonzero((s[1:-1] > s[:-2]) & (s[1:-1] >= s[2:])) + 1
    np.testing.assert_allclose(np.diff(t[peaks]), 4.0, atol=0.02)
    assert float(t[peaks[0]]) == pytest.approx(2.0, abs=0.02)


def test_lujan_shape_hand_values():
    # d(t) = b sin^(2n)(pi t / tau): at t = tau/4, b (1/2)^n = 8 / 4 = 2 mm for n = 2.
    p = br.sample_breathing(jax.random.PRNGKey(0), FIXED)
    s, _, _ = trace(p, jnp.array([1.0, 2.0, 4.0]))
    np.testing.assert_allclose(np.asarray(s), [2.0, 8.0, 0.0], atol=1e-4)


def test_cycle_variation_statistics():
    cfg = br.BreathingConfig(n_cycles=400, period_s=(4.0, 4.0), amplitude_mm=(8.0, 8.0), period_cv=0.1,
                             amplitude_cv=0.15)
    p = br.sample_breathing(jax.random.PRNGKey(1), cfg)
    dur = np.diff(np.asarray(p.starts_s))
    amp = np.asarray(p.amplitude_mm)
    assert dur.mean() == pytest.approx(4.0, abs=4 * 0.4 / np.sqrt(400))
    assert dur.std() == pytest.approx(0.4, rel=0.2)
    assert amp.mean() == pytest.approx(8.0, abs=4 * 1.2 / np.sqrt(400))
    assert amp.std() == pytest.approx(1.2, rel=0.2)


def test_anatomy_follows_fraction_and_moves_caudally():
    p = br.sample_breathing(jax.random.PRNGKey(0), FIXED)
    t = jnp.linspace(0.0, 8.0, 81)
    s, a, _ = trace(p, t)
    np.testing.assert_allclose(np.asarray(a[:, 2]), 0.5 * np.asarray(s), atol=1e-5)
    np.testing.assert_allclose(np.asarray(a[:, 1]), -0.75 * np.asarray(s), atol=1e-5)
    np.testing.assert_allclose(np.asarray(a[:, 0]), 0.0)


def test_breath_hold_pattern_and_button():
    cfg = br.BreathingConfig(mode="breath_hold", n_free_breaths=2, hold_s=(8.0, 8.0), period_s=(4.0, 4.0),
                             period_cv=0.0, amplitude_cv=0.0, phase=(0.0, 0.0))
    p = br.sample_breathing(jax.random.PRNGKey(0), cfg)
    t = jnp.arange(0.0, 32.0, 0.05)
    s, _, b = trace(p, t)
    s, b, t = np.asarray(s), np.asarray(b), np.asarray(t)
    hold = t < 8.0 - 1e-6
    assert np.all(b[hold]) and np.all(s[hold] == 0.0)  # exhale held, button pressed
    free = (t > 8.0 + 1e-6) & (t < 16.0 - 1e-6)
    assert not b[free].any() and s[free].max() > 5.0  # then free breaths
    assert np.all(b[(t > 16.0 + 1e-6) & (t < 24.0 - 1e-6)])  # next hold after 2 breaths


def test_same_seed_same_bits_and_vmap():
    cfg = br.BreathingConfig()
    keys = jax.random.split(jax.random.PRNGKey(5), 4)
    batch = jax.vmap(br.sample_breathing, in_axes=(0, None))(keys, cfg)
    t = jnp.linspace(0.0, 30.0, 50)
    sb, ab, _ = jax.jit(jax.vmap(trace, in_axes=(0, None)))(batch, t)
    for i in range(4):
        pi = br.sample_breathing(keys[i], cfg)
        again = br.sample_breathing(keys[i], cfg)
        for x, y in zip(jax.tree.leaves(pi), jax.tree.leaves(again)):
            np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
        si, ai, _ = trace(pi, t)
        np.testing.assert_allclose(np.asarray(sb[i]), np.asarray(si), rtol=1e-5, atol=1e-4)
        np.testing.assert_allclose(np.asarray(ab[i]), np.asarray(ai), rtol=1e-5, atol=1e-4)


def test_beyond_table_stays_at_exhale():
    p = br.sample_breathing(jax.random.PRNGKey(0), br.BreathingConfig(n_cycles=4))
    s, _, _ = trace(p, jnp.array([float(p.starts_s[-1]) + 10.0]))
    assert float(s[0]) == 0.0
