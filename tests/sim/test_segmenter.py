"""Emulated segmenter: exact at zero rates, event rates as configured, failure shapes."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from sim.segmenter import emulated as sg

H = W = 48


def scene():
    """A disk aorta (label) and a dark IVC-like disk beside it in a grey fan-less image."""
    yy, xx = np.mgrid[0:H, 0:W]
    aorta = (yy - 24) ** 2 + (xx - 30) ** 2 <= 7**2
    ivc = (yy - 26) ** 2 + (xx - 12) ** 2 <= 5**2
    img = np.full((H, W), 0.55, np.float32)
    img[aorta | ivc] = 0.05
    img[:2] = 0.0  # a strip outside the fan
    return jnp.asarray(aorta.astype(np.int32)), jnp.asarray(img), ivc


def test_zero_rates_exact_truth():
    lab, img, _ = scene()
    f = jax.jit(sg.segment, static_argnames="cfg")
    for i in range(3):
        m = f(lab, img, jax.random.PRNGKey(i), cfg=sg.SegmenterConfig(), motion_speed_mm_s=50.0)
        np.testing.assert_array_equal(np.asarray(m), np.asarray(lab))


RATES = sg.SegmenterConfig(drop_rate=0.2, under_rate=0.25, over_rate=0.25, fp_rate=0.3)


@pytest.fixture(scope="module")
def batch():
    lab, img, ivc = scene()
    n = 600
    keys = jax.random.split(jax.random.PRNGKey(0), n)
    f = jax.jit(jax.vmap(lambda k, s: sg.segment_with_info(lab, img, k, RATES, s), in_axes=(0, None)))
    masks, info = f(keys, 0.0)
    fast = f(keys, 10.0)[1]  # speed = motion_ref: rates double
    return np.asarray(lab).astype(bool), ivc, np.asarray(masks).astype(bool), {k: np.asarray(v) for k, v in info.items()}, {
        k: np.asarray(v) for k, v in fast.items()}


def test_event_rates_within_sampling_error(batch):
    _, _, _, info, fast = batch
    n = info["dropped"].size
    for name, p in [("dropped", 0.2), ("under", 0.25), ("over", 0.25), ("fp", 0.3)]:
        assert info[name].mean() == pytest.approx(p, abs=4 * np.sqrt(p * (1 - p) / n)), name
    for name, p in [("dropped", 0.4), ("under", 0.5), ("over", 0.5), ("fp", 0.6)]:
        assert fast[name].mean() == pytest.approx(p, abs=4 * np.sqrt(p * (1 - p) / n)), name


def test_failure_shapes(batch):
    truth, ivc, masks, info, _ = batch
    area = masks.sum((1, 2))
    inside = (masks & truth).sum((1, 2))
    outside = (masks & ~truth).sum((1, 2))
    d, u, o, fp = info["dropped"], info["under"], info["over"], info["fp"]
    assert np.all(area[d] == 0)
    keep = ~d
    assert np.all(area[keep & u & ~fp] < truth.sum())
    assert np.all(outside[keep & u & ~fp] == 0)
    assert np.all((area[keep & o & ~fp] > truth.sum()) & (inside[keep & o & ~fp] == truth.sum()))
    clean = keep & ~u & ~o & ~fp
    assert np.all(np.all(masks[clean] == truth, axis=(1, 2)))
    # False positives land on the dark look-alike.
    fp_px = masks[keep & fp & ~o] & ~truth
    assert np.all((fp_px & ivc).sum((1, 2)) > 0.5 * ivc.sum())


def test_jitter_moves_boundary_a_little():
    lab, img, _ = scene()
    cfg = sg.SegmenterConfig(jitter_px=1.0)
    m = np.asarray(jax.jit(sg.segment, static_argnames="cfg")(lab, img, jax.random.PRNGKey(0), cfg=cfg))
    t = np.asarray(lab)
    diff = (m != t).sum()
    assert 0 < diff < 0.5 * t.sum()


@pytest.mark.parametrize("radius_px", [9, 15])
def test_jitter_keeps_the_true_area(radius_px):
    """Zero-mean boundary jitter must not shrink a convex mask (the blurred mask's 0.5 level
    lies inside it by ~ s^2 / 2R px: 20 % of the area of a 9 px disk before re-levelling).
    One draw moves the whole boundary coherently (+-20 %), so the mean is over 48 draws."""
    yy, xx = np.mgrid[0:96, 0:96]
    lab = jnp.asarray(((yy - 48) ** 2 + (xx - 45) ** 2 <= radius_px**2).astype(np.int32))
    cfg = sg.SegmenterConfig(jitter_px=0.5)
    img = jnp.ones((96, 96), jnp.float32)
    keys = jax.random.split(jax.random.PRNGKey(0), 48)
    areas = jax.jit(jax.vmap(lambda k: sg.segment(lab, img, k, cfg).sum()))(keys)
    assert abs(float(np.mean(areas)) / float(lab.sum()) - 1.0) < 0.04
