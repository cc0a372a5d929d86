"""Per-frame SE(3) pose refinement (issue 35): the exponential map against scipy's matrix
exponential, zero corrections are the plain fit, a jittered sweep's poses are recovered, BARF
weights, corrected poses, pose errors, seeds vmap and resume exactly."""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg

from inrjax.data.synthetic import default_geometry, tube_sweep
from inrjax.inr import pose_refine
from inrjax.inr.data import make_fit_data
from inrjax.inr.encoding import positional_encoding
from inrjax.inr.loop import run_fit
from inrjax.inr.pose_refine import PoseRefineConfig
from inrjax.inr.siren import ModelConfig
from inrjax.inr.train import Hyper, TrainConfig, make_fit
from tests.inr.fit_checks import resume_is_exact, vmapped_seeds_equal_separate_fits
from inrjax.metrics.pose_error import pose_errors
from inrjax.settings import SettingError

TINY = ModelConfig(num_freqs=3, depth=2, width=32)
POSE = PoseRefineConfig(enabled=True)
TRAIN = TrainConfig(batch="pixels", batch_size=128, steps=40, steps_per_chunk=10)


def _hat(omega, v):
    m = np.zeros((4, 4))
    m[:3, :3] = [[0, -omega[2], omega[1]], [omega[2], 0, -omega[0]], [-omega[1], omega[0], 0]]
    m[:3, 3] = v
    return m


@pytest.mark.parametrize("scale", [0.0, 1e-6, 1e-3, 0.3, 2.5])
def test_se3_exp_is_the_matrix_exponential(scale):
    rng = np.random.default_rng(0)
    omega, v = rng.normal(size=3) * scale, rng.normal(size=3) * 3.0
    want = scipy.linalg.expm(_hat(omega, v))
    rot, t = pose_refine.se3_exp(jnp.asarray(omega, jnp.float32), jnp.asarray(v, jnp.float32))
    np.testing.assert_allclose(rot, want[:3, :3], atol=2e-6)
    np.testing.assert_allclose(t, want[:3, 3], atol=2e-5 * np.abs(v).max())


def test_se3_exp_gradient_is_finite_at_zero():
    g = jax.grad(lambda x: jnp.sum(pose_refine.apply(x, jnp.zeros((1, 3)), jnp.ones((1, 3)), 50.0)))(
        jnp.zeros((1, 6)))
    assert np.isfinite(np.asarray(g)).all()
    # at zero a translation moves the point one for one; rho = omega * 50 mm of arc
    np.testing.assert_allclose(np.asarray(g)[0, 3:], 1.0)


def test_zero_correction_is_the_identity_and_rotates_about_the_frame_centre():
    world = jnp.asarray([[10.0, -4.0, 3.0], [0.0, 0.0, 0.0]])
    centre = jnp.asarray([[1.0, 2.0, 3.0], [1.0, 2.0, 3.0]])
    np.testing.assert_array_equal(pose_refine.apply(jnp.zeros((2, 6)), centre, world, 50.0), world)
    # 90 degrees about z (rho = pi/2 * 50 mm): the centre stays, the rest turns about it
    xi = jnp.asarray([[0.0, 0.0, 25.0 * np.pi, 0.0, 0.0, 0.0]] * 2)
    got = np.asarray(pose_refine.apply(xi, centre, jnp.asarray([[1.0, 2.0, 3.0], [2.0, 2.0, 3.0]]), 50.0))
    np.testing.assert_allclose(got, [[1.0, 2.0, 3.0], [1.0, 3.0, 3.0]], atol=1e-5)


def test_frequency_weights_rise_coarse_to_fine():
    cfg = PoseRefineConfig(enabled=True, c2f_start=0.1, c2f_end=0.5)
    np.testing.assert_array_equal(pose_refine.frequency_weights(4, jnp.float32(0.05), cfg), np.zeros(4))
    np.testing.assert_array_equal(pose_refine.frequency_weights(4, jnp.float32(0.6), cfg), np.ones(4))
    mid = np.asarray(pose_refine.frequency_weights(4, jnp.float32(0.3), cfg))  # alpha = 2: two on
    np.testing.assert_allclose(mid, [1.0, 1.0, 0.0, 0.0], atol=1e-6)
    p = jnp.asarray([0.3, -0.2, 0.9])
    np.testing.assert_array_equal(positional_encoding(p, 4, True, jnp.ones(4)), positional_encoding(p, 4))
    with pytest.raises(SettingError, match="c2f_end"):
        PoseRefineConfig(c2f_start=0.5, c2f_end=0.4)
    with pytest.raises(SettingError, match="radius_mm"):
        PoseRefineConfig(radius_mm=0.0)


@functools.lru_cache(maxsize=None)
def _tube():
    sweep, _ = tube_sweep(num_frames=24, length_mm=36.0, geometry=default_geometry(16, 16))
    return sweep


def test_frozen_refinement_is_the_plain_model():
    """Zero corrections with their lr at 0: the field trains exactly as without them."""
    sweep = _tube()
    data = make_fit_data(sweep)
    plain = make_fit(TINY, TRAIN, sweep.num_frames, sweep.image_shape)
    refined = make_fit(dataclasses.replace(TINY, pose_refine=POSE), TRAIN, sweep.num_frames, sweep.image_shape)
    a, _ = run_fit(plain, data, jax.random.PRNGKey(1), Hyper.from_config(TRAIN), progress=False)
    frozen = dataclasses.replace(POSE, lr_scale=0.0)
    b, _ = run_fit(refined, data, jax.random.PRNGKey(1), Hyper.from_config(TRAIN, None, frozen), progress=False)
    assert not np.asarray(b.params["pose"]["xi"]).any()
    jax.tree.map(lambda x, y: np.testing.assert_array_equal(x, y), a.params, b.params["field"])
    np.testing.assert_array_equal(refined.corrections.corrected_poses(b.params, data, sweep.W_T_I), sweep.W_T_I)


def test_corrected_poses_are_the_corrections_applied_to_the_frames():
    sweep = _tube()
    data = make_fit_data(sweep)
    fit = make_fit(dataclasses.replace(TINY, pose_refine=POSE), TRAIN, sweep.num_frames, sweep.image_shape)
    params = fit.init(jax.random.PRNGKey(0), data, Hyper.from_config(TRAIN, None, POSE)).params
    xi = np.random.default_rng(1).normal(size=(sweep.num_frames, 6)) * [5.0, 5.0, 5.0, 1.0, 1.0, 1.0]
    params = {**params, "pose": {"xi": jnp.asarray(xi, jnp.float32)}}
    got = fit.corrections.corrected_poses(params, data, sweep.W_T_I)
    rot, t = (np.asarray(a, np.float64) for a in pose_refine.se3_exp(jnp.asarray(xi[:, :3] / 50.0), jnp.asarray(xi[:, 3:])))
    h, w = sweep.image_shape
    c = (sweep.W_T_I @ np.array([0.5 * (w - 1), 0.5 * (h - 1), 0.0, 1.0]))[:, :3]
    G = np.tile(np.eye(4), (sweep.num_frames, 1, 1))
    G[:, :3, :3] = rot
    G[:, :3, 3] = c + t - np.einsum("nij,nj->ni", rot, c)
    np.testing.assert_allclose(got, G @ sweep.W_T_I, atol=2e-4)


def test_pose_errors_separate_the_common_offset():
    sweep = _tube()
    n = sweep.num_frames
    frames = np.arange(n)
    zero = pose_errors(sweep.W_T_I, sweep.W_T_I, sweep.image_shape, frames)
    assert all(abs(v) < 1e-9 for v in zero.values()), zero
    shifted = sweep.W_T_I.copy()
    shifted[:, :3, 3] += [0.6, 0.0, 0.8]  # the same 1 mm for every frame: no frame-to-frame error
    got = pose_errors(shifted, sweep.W_T_I, sweep.image_shape, frames)
    assert got["pose_error_mm"] == pytest.approx(1.0) and got["pose_error_relative_mm"] == pytest.approx(0.0, abs=1e-9)
    jitter = sweep.W_T_I.copy()
    jitter[::2, :3, 3] += [1.0, 0.0, 0.0]  # half the frames 1 mm off: 0.5 mm from the mean each
    got = pose_errors(jitter, sweep.W_T_I, sweep.image_shape, frames)
    assert got["pose_error_mm"] == pytest.approx(0.5) and got["pose_error_relative_mm"] == pytest.approx(0.5)


def test_refinement_recovers_frame_to_frame_jitter():
    """Every other frame of a tube sweep recorded 2 mm to the side (the tube jumps in the images, of
    2.2 mm pixels): the refined poses' frame-to-frame error falls to under 0.6 of the recorded one
    (0.40 measured). Smoothness is off (it would hold an alternating correction back); the common
    part is the prior's (zero); the encoding's L = 2 cannot draw the zig-zag into the field."""
    true_sweep, _ = tube_sweep(num_frames=24, length_mm=36.0, geometry=default_geometry(32, 32))
    recorded = true_sweep.W_T_I.copy()
    recorded[::2, :3, 3] += [2.0, 0.0, 0.0]
    sweep = true_sweep.replace(W_T_I=recorded)
    data = make_fit_data(sweep)
    cfg = dataclasses.replace(POSE, smooth=0.0, lr_scale=10.0)
    model = dataclasses.replace(ModelConfig(num_freqs=2, depth=2, width=64), pose_refine=cfg)
    tc = TrainConfig(batch="pixels", batch_size=1024, steps=600, steps_per_chunk=600, lr=3e-3, lr_final_factor=0.1,
                     slab_mm=2.0)
    fit = make_fit(model, tc, sweep.num_frames, sweep.image_shape)
    state, _ = run_fit(fit, data, jax.random.PRNGKey(0), Hyper.from_config(tc, None, cfg), progress=False)
    frames = np.arange(sweep.num_frames)
    before = pose_errors(recorded, true_sweep.W_T_I, sweep.image_shape, frames)["pose_error_relative_mm"]
    after = pose_errors(fit.corrections.corrected_poses(state.params, data, recorded), true_sweep.W_T_I,
                        sweep.image_shape, frames)["pose_error_relative_mm"]
    assert before == pytest.approx(1.0)
    assert after < 0.6 * before, (before, after)


def test_refinement_seeds_vmap_and_resume_exactly(tmp_path):
    sweep = _tube()
    data = make_fit_data(sweep)
    fit = make_fit(dataclasses.replace(TINY, pose_refine=POSE), TRAIN, sweep.num_frames, sweep.image_shape)
    hyper = Hyper.from_config(TRAIN, None, POSE)
    singles = vmapped_seeds_equal_separate_fits(fit, data, hyper)
    assert np.abs(np.asarray(singles[0]["pose"]["xi"])).max() > 1e-4
    resume_is_exact(fit, data, hyper, tmp_path, {"pose": repr(POSE)}, singles[0])


def test_coarse_to_fine_fit_starts_on_the_raw_coordinates():
    """BARF schedule over the first half: at step 0 every frequency weighs 0, so the encoded point is
    the raw point followed by zeros; the fit trains (finite loss) and its corrections move."""
    sweep = _tube()
    data = make_fit_data(sweep)
    cfg = dataclasses.replace(POSE, c2f_end=0.5)
    fit = make_fit(dataclasses.replace(TINY, pose_refine=cfg), TRAIN, sweep.num_frames, sweep.image_shape)
    w0 = fit.corrections.frequency_weights(TINY.num_freqs, jnp.int32(0), fit.total_steps)
    p = jnp.asarray([0.2, -0.4, 0.7])
    np.testing.assert_array_equal(positional_encoding(p, TINY.num_freqs, True, w0)[3:], 0.0)
    state, hist = run_fit(fit, data, jax.random.PRNGKey(0), Hyper.from_config(TRAIN, None, cfg), progress=False)
    assert np.isfinite(hist[-1]["loss"]) and np.abs(np.asarray(state.params["pose"]["xi"])).max() > 0
