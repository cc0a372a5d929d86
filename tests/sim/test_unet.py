"""The U-Net and its training: any frame size, a tiny net lowers its loss on tiny simulated
frames, host-loop and scanned chunks agree, augmentation keeps the fan."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from sim.anatomy import presets
from sim.segmenter import data as sd
from sim.segmenter import train as st
from sim.imaging import ultrasound as us
from sim.segmenter.unet import UNetConfig, make_unet

TINY_US = us.UltrasoundConfig(width_px=32, height_px=32, n_lines=16, n_samples=64)
TINY_NET = UNetConfig(features=(4, 8), groups=2)


@pytest.mark.parametrize("stride", [1, 2])
def test_any_frame_size_gives_logits_of_that_size(stride):
    cfg = UNetConfig(features=(4, 8), groups=2, input_stride=stride, refine_features=4)
    init, apply = make_unet(cfg)
    params = init(jax.random.PRNGKey(0))
    x = jax.random.uniform(jax.random.PRNGKey(1), (2, 30, 44))
    assert apply(params, x).shape == (2, 30, 44, 2)
    # padding is only zeros past the frame: a frame and the same frame inside a batch agree
    np.testing.assert_allclose(apply(params, x[:1]), apply(params, x)[:1], atol=1e-5)


@pytest.fixture(scope="module")
def tiny_frames():
    return sd.simulate_frames([presets.random_preset(1000)], 16, jax.random.PRNGKey(0), TINY_US)


def test_tiny_frames_have_aorta_and_ivc_negatives(tiny_frames):
    area = tiny_frames.label.reshape(16, -1).sum(1)
    assert tiny_frames.image.shape == (16, 32, 32) and (area > 0).mean() > 0.5
    fan = tiny_frames.image > 0
    assert not (tiny_frames.label.astype(bool) & ~fan).any()  # labels only inside the fan


def test_tiny_net_lowers_its_loss(tiny_frames):
    train = st.TrainConfig(steps=60, batch_size=8, lr=1e-2, warmup_steps=5, steps_per_chunk=10)
    _, hist = st.fit(TINY_NET, train, sd.AugmentConfig(), tiny_frames, jax.random.PRNGKey(0),
                     TINY_US.dynamic_range_db, log=lambda *_: None)
    assert len(hist) == 6 and hist[-1]["step"] == 60
    assert hist[-1]["loss"] < 0.8 * hist[0]["loss"]
    assert hist[-1]["ce"] < 0.5 * hist[0]["ce"]


def test_host_loop_equals_scanned_chunk(tiny_frames):
    train = st.TrainConfig(steps=3, batch_size=4, steps_per_chunk=3)
    init, step, run_chunk = st.make_train(TINY_NET, train, sd.AugmentConfig(), TINY_US.dynamic_range_db)
    s0 = init(jax.random.PRNGKey(0), (32, 32))
    x, y, k = jnp.asarray(tiny_frames.image), jnp.asarray(tiny_frames.label), jax.random.PRNGKey(3)
    s_scan, m_scan = jax.jit(run_chunk)(s0, x, y, k)
    s, f = s0, jax.jit(step)
    for _ in range(3):
        s, m = f(s, x, y, k)
    for a, b in zip(jax.tree_util.tree_leaves(s_scan.params), jax.tree_util.tree_leaves(s.params)):
        np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(m_scan["loss"][-1], m["loss"], rtol=1e-4)


def test_loss_of_perfect_and_empty_predictions():
    y = jnp.zeros((1, 8, 8), jnp.int32).at[0, 2:5, 2:5].set(1)
    perfect = jnp.where(y[..., None] == jnp.arange(2), 20.0, -20.0)
    loss, aux = st.loss_fn(perfect, y, 1.0)
    assert float(loss) < 1e-6 and float(aux["soft_dice"]) == pytest.approx(1.0, abs=1e-6)
    empty = jnp.stack([jnp.full((1, 8, 8), 20.0), jnp.full((1, 8, 8), -20.0)], -1)
    # soft Dice of an empty prediction of a 9 px aorta: (0 + 1) / (0 + 9 + 1)
    assert float(st.loss_fn(empty, y, 1.0)[1]["soft_dice"]) == pytest.approx(0.1, abs=1e-6)


def test_augment_identity_and_fan(tiny_frames):
    img, lab = jnp.asarray(tiny_frames.image[0], jnp.float32), jnp.asarray(tiny_frames.label[0], jnp.int32)
    off = sd.AugmentConfig(gain_db=(0, 0), contrast=(1, 1), tgc_db=(0, 0), zoom_prob=0.0, blur=(0, 0), speckle=(0, 0))
    x, y = sd.augment(img, lab, jax.random.PRNGKey(0), off, 50.0)
    np.testing.assert_allclose(x, img, atol=1e-6)
    np.testing.assert_array_equal(y, lab)
    xs, ys = jax.vmap(lambda k: sd.augment(img, lab, k, sd.AugmentConfig(zoom_prob=1.0), 50.0))(
        jax.random.split(jax.random.PRNGKey(1), 8))
    fan = np.asarray(img) > 0
    assert np.all((np.asarray(xs) > 0) == fan)  # the fan is unchanged, in-fan pixels >= FAN_FLOOR
    assert np.all(np.asarray(xs) <= 1.0) and not np.asarray(ys)[:, ~fan].any()
    assert np.abs(np.asarray(xs) - np.asarray(img)).mean() > 0.01  # and it does change the image
