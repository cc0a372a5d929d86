"""The breathing-corrected 4D fit (issue 10): recovers a known motion, starts as the plain model,
vmaps over seeds, resumes exactly, and reports bad breathing input clearly."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from inrjax.breathing.exhale_minima import NoExhaleMinimaError
from inrjax.breathing.selection import BreathingConfig, breathing_state
from inrjax.breathing.state import breathing_state_mm
from inrjax.data import calibration
from inrjax.data.synthetic import default_geometry, tube_sweep
from inrjax.grid import Grid
from inrjax.inr import motion as motion_lib
from inrjax.inr import train as train_lib
from inrjax.inr.data import bounding_box_mm, make_fit_data
from inrjax.inr.loop import run_fit
from inrjax.inr.motion_start import starting_motion
from inrjax.inr.siren import ModelConfig
from inrjax.inr.train import Hyper, TrainConfig, make_fit
from inrjax.io.checkpoints import CheckpointStore
from tests.inr.fit_checks import vmapped_seeds_equal_separate_fits
from inrjax.metrics.holdout import equivalent_radius_mm
from inrjax.sampling.coverage import coverage_mask
from inrjax.sampling.grid import sample_field
from inrjax.types import Truth

TINY = ModelConfig(num_freqs=3, depth=2, width=32)
W_TRUE = (0.4, 0.0, 0.7)  # the tube moves 0.4 mm laterally and 0.7 mm up per mm of skin rise


def _breathing_sweep(num_frames=24, px=16, frame_rate_hz=4.0):
    """A tube sweep breathing 5 mm with a 2.5 s period: exhale minima inside at 2.5 s, 5 s, ..."""
    return tube_sweep(num_frames=num_frames, length_mm=1.5 * num_frames, geometry=default_geometry(px, px),
                      breathing_mm=5.0, breathing_period_s=2.5, motion_w=W_TRUE, frame_rate_hz=frame_rate_hz)


def _data(sweep):
    s, _ = breathing_state_mm(sweep.trajectory, sweep.timestamps)
    return make_fit_data(sweep, breath_mm=s), s


def _tube_errors(fit, state, sweep, data, phantom):
    """``(radius error, wall error)`` in mm of the fitted exhale tube inside the imaged region:
    the equivalent radius of its cross-sections against the truth, and the area where fit and
    truth disagree per mm of true wall (the mean wall displacement; a tube smeared by breathing
    keeps its area but moves)."""
    W_T_I = fit.corrections.corrected_poses(state.params, data, sweep.W_T_I)
    fan = calibration.fan_mask(sweep.geometry)
    lo, hi = bounding_box_mm(W_T_I, fan)
    grid = Grid.covering(lo, hi, 1.0)
    _, probs = sample_field(fit.apply, state.params, state.center_mm, state.half_extent_mm, grid, 65536)
    fg = 1.0 - probs[..., 0]
    r = equivalent_radius_mm(fg, grid.spacing_mm)
    centres = grid.voxel_centres(np.arange(grid.num_voxels)).reshape(grid.shape + (3,))
    covered = coverage_mask(W_T_I, fan, grid)
    wrong = ((fg > 0.5) != (phantom.label(centres) > 0)) & covered
    k = grid.shape[1]
    band = slice(int(0.15 * k), int(0.85 * k))  # the equivalent radius' trim: not the sweep's ends
    per_slice_mm2 = wrong[:, band].sum((0, 2)) * grid.spacing_mm[0] * grid.spacing_mm[2]
    return float(abs(r.mean() - phantom.radius_mm)), float(per_slice_mm2.mean() / (2 * np.pi * phantom.radius_mm))


def test_motion_fit_recovers_w_and_beats_the_uncorrected_fit():
    """Every frame of a breathing tube sweep: the correction learns w_true and the exhale tube
    comes out with the right radius in the right place; the uncorrected fit of the same frames
    puts it at its mean breathing offset."""
    sweep, phantom = _breathing_sweep(num_frames=60, px=20, frame_rate_hz=10.0)
    data, s = _data(sweep)
    assert s.max() == pytest.approx(5.0, abs=0.05)
    tc = TrainConfig(batch="pixels", batch_size=1024, steps=300, steps_per_chunk=300, lr=3e-3, lr_final_factor=0.1)
    model = ModelConfig(num_freqs=4, depth=2, width=64)
    # 300 steps instead of the fast preset's 1000: the correction's lr scaled up to travel as far
    mc = motion_lib.MotionConfig(lr_scale=30.0)
    errs, w = {}, None
    for name, m in (("motion", mc), ("plain", None)):
        fit = make_fit(model, tc, sweep.num_frames, sweep.image_shape, motion=m)
        state, _ = run_fit(fit, data, jax.random.PRNGKey(0), Hyper.from_config(tc, m), progress=False)
        errs[name] = _tube_errors(fit, state, sweep, data, phantom)
        if m:
            w = np.asarray(state.params["motion"]["w"])
    # x and z: across the tube; y runs along it, where a tube looks the same shifted (not observable)
    np.testing.assert_allclose(w[[0, 2]], np.asarray(W_TRUE)[[0, 2]], atol=0.1)
    (r_motion, c_motion), (r_plain, c_plain) = errs["motion"], errs["plain"]
    assert r_motion < 0.3 and r_motion < r_plain, errs
    assert c_motion < 0.3 and 2 * c_motion < c_plain, errs  # uncorrected: smeared by breathing (0.2 vs 0.6 mm)


SMALL_TRAIN = {"pixels": TrainConfig(batch="pixels", batch_size=128, steps=40, steps_per_chunk=10),
               "slice": TrainConfig(batch="slice", epochs=2, steps_per_chunk=48)}


@functools.lru_cache(maxsize=None)
def _small(batch: str):
    """``(sweep, data, plain fit, motion fit)`` on the small breathing sweep, built once so the
    tests below share compiled programs (the correction's lr and weights are traced knobs)."""
    sweep, _ = _breathing_sweep()
    data, _ = _data(sweep)
    kw = dict(pixels_per_slice=int(data.num_pixels)) if batch == "slice" else {}
    tc = SMALL_TRAIN[batch]
    return (sweep, data, make_fit(TINY, tc, sweep.num_frames, sweep.image_shape, **kw),
            make_fit(TINY, tc, sweep.num_frames, sweep.image_shape, motion=motion_lib.MotionConfig(), **kw))


# slice batches share the correction's code path (to_unit) with pixel batches; their two extra
# compiles (~10 s) run with the slow tests
@pytest.mark.parametrize("batch", ["pixels", pytest.param("slice", marks=pytest.mark.slow)])
def test_frozen_correction_is_the_plain_model(batch):
    """Zero-initialised: with the correction's lr at 0 the field trains exactly as without it;
    with its lr on, the correction moves (both batch kinds)."""
    _, data, plain, motion = _small(batch)
    tc = SMALL_TRAIN[batch]
    frozen = motion_lib.MotionConfig(lr_scale=0.0)
    traces = train_lib.TRACE_COUNT["run_chunk"]
    a, _ = run_fit(plain, data, jax.random.PRNGKey(1), Hyper.from_config(tc), progress=False)
    b, _ = run_fit(motion, data, jax.random.PRNGKey(1), Hyper.from_config(tc, frozen), progress=False)
    assert not np.asarray(b.params["motion"]["w"]).any() and not np.asarray(b.params["motion"]["delta"]).any()
    jax.tree.map(lambda x, y: np.testing.assert_array_equal(x, y), a.params, b.params["field"])
    c, _ = run_fit(motion, data, jax.random.PRNGKey(1), Hyper.from_config(tc, motion_lib.MotionConfig()),
                   progress=False)
    assert np.abs(np.asarray(c.params["motion"]["w"])).max() > 1e-3
    # the correction's lr and weights are traced: one compile serves both motion fits
    assert train_lib.TRACE_COUNT["run_chunk"] - traces <= 2


def test_motion_seeds_vmapped_equal_separate_fits():
    _, data, _, fit = _small("pixels")
    hyper = Hyper.from_config(SMALL_TRAIN["pixels"], motion_lib.MotionConfig())
    vmapped_seeds_equal_separate_fits(fit, data, hyper)


def test_motion_fit_resumes_exactly(tmp_path):
    """The correction is part of the checkpointed state: stop after 2 of 4 chunks, resume, same result."""
    _, data, _, fit = _small("pixels")
    mc = motion_lib.MotionConfig()
    hyper, key = Hyper.from_config(SMALL_TRAIN["pixels"], mc), jax.random.PRNGKey(2)
    ref, ref_hist = run_fit(fit, data, key, hyper, progress=False)
    store = lambda: CheckpointStore(tmp_path, {"motion": repr(mc)})  # noqa: E731
    run_fit(fit, data, key, hyper, progress=False, checkpoints=store(), stop_after_chunks=2)
    got, hist = run_fit(fit, data, key, hyper, progress=False, checkpoints=store())
    assert len(hist) == len(ref_hist) == 4
    for a, b in ((got.params, ref.params), (got.opt_state, ref.opt_state)):
        jax.tree.map(lambda x, y: np.testing.assert_allclose(x, y, rtol=0, atol=1e-6), a, b)


def test_motion_mode_needs_a_breathing_trace():
    sweep, _ = _breathing_sweep()
    cfg = BreathingConfig(mode="motion")
    with pytest.raises(ValueError, match="no probe-tip trajectory"):
        breathing_state(cfg, sweep.replace(trajectory=None))
    still = sweep.replace(trajectory=sweep.trajectory * np.array([1.0, 1.0, 0.0]))  # probe never rises
    with pytest.raises(NoExhaleMinimaError, match="breathing state for the motion model"):
        breathing_state(cfg, still)


def test_regulariser_and_shift_by_hand():
    p = {"w": jnp.array([0.0, -1.0, 0.5]), "delta": jnp.array([[0.0, 0, 0], [1.0, 0, 0], [0.0, 0, 0], [0, 0, 0]])}
    np.testing.assert_allclose(motion_lib.shift_mm(p, jnp.array([2.0, 2.0]), jnp.array([0, 1])),
                               [[0.0, -2.0, 1.0], [1.0, -2.0, 1.0]])
    # mean |delta|^2 = 1/4; second differences of x = (0, 1, 0, 0): (-2, 1) -> mean square 2.5
    assert float(motion_lib.regulariser(p, 1.0, 0.0)) == pytest.approx(0.25)
    assert float(motion_lib.regulariser(p, 0.0, 1.0)) == pytest.approx(2.5)


def test_warmup_fits_reference_frames_alone_with_the_correction_frozen():
    """``warmup=0.5``: for the first half of the steps the correction stays exactly zero and the
    frames above ``reference_mm`` carry no loss (scrambling them changes nothing); after it the
    correction moves."""
    sweep, data, _, _ = _small("pixels")
    tc = SMALL_TRAIN["pixels"]  # 40 steps in chunks of 10: the warm-up is the first 2 chunks
    mc = motion_lib.MotionConfig(warmup=0.5, reference_mm=1.0)
    fit = make_fit(TINY, tc, sweep.num_frames, sweep.image_shape, motion=mc)
    hyper = Hyper.from_config(tc, mc)
    moving = np.asarray(data.breath_mm) > mc.reference_mm
    assert 0 < moving.sum() < len(moving)
    scrambled = data.replace(frames=jnp.where(moving[:, None, None], 1.0 - data.frames, data.frames),
                             labels=jnp.where(moving[:, None, None], 1 - data.labels, data.labels))
    chunk = jax.jit(fit.run_chunk)
    states = []
    for d in (data, scrambled):
        st = fit.init(jax.random.PRNGKey(3), d, hyper)
        for _ in range(2):
            st, _ = chunk(st, d, hyper)
        states.append(st)
    assert not np.asarray(states[0].params["motion"]["w"]).any()
    assert not np.asarray(states[0].params["motion"]["delta"]).any()
    jax.tree.map(lambda x, y: np.testing.assert_array_equal(x, y), states[0].params, states[1].params)
    st = states[0]
    for _ in range(2):
        st, _ = chunk(st, data, hyper)
    assert np.abs(np.asarray(st.params["motion"]["w"])).max() > 1e-3
    with pytest.raises(ValueError, match="warmup"):
        motion_lib.MotionConfig(warmup=1.0)


def test_oracle_fixes_the_true_w_and_needs_a_simulated_truth():
    cfg = motion_lib.MotionConfig(w_from_truth=True)
    got, _ = starting_motion(cfg, None, None, None, truth_w=(0.0, -0.8, 0.6))
    assert got.init_w == pytest.approx((0.0, -0.8, 0.6)) and got.lr_scale == 0.0 and not got.residual
    np.testing.assert_allclose(motion_lib.init_params(4, got)["w"], [0.0, -0.8, 0.6], rtol=1e-6)
    with pytest.raises(ValueError, match="no true motion"):
        starting_motion(cfg, None, None, None, truth_w=Truth().motion_w)
    with pytest.raises(ValueError, match="init_w"):
        motion_lib.MotionConfig(init_w=(0.0, float("nan"), 1.0))


def test_hold_axis_keeps_w_along_it_and_learns_the_rest():
    sweep, data, _, _ = _small("pixels")
    tc = SMALL_TRAIN["pixels"]
    mc = motion_lib.MotionConfig(init_w=(0.0, -0.5, 0.0), hold_axis=(0.0, 1.0, 0.0))
    fit = make_fit(TINY, tc, sweep.num_frames, sweep.image_shape, motion=mc)
    st, _ = run_fit(fit, data, jax.random.PRNGKey(4), Hyper.from_config(tc, mc), progress=False)
    w = np.asarray(st.params["motion"]["w"])
    assert w[1] == np.float32(-0.5) and np.abs(w[[0, 2]]).max() > 1e-3
    with pytest.raises(ValueError, match="unit 3-vector"):
        motion_lib.MotionConfig(hold_axis=(0.0, 2.0, 0.0))


def test_w_lr_scale_zero_holds_w_while_the_residuals_learn():
    sweep, data, _, _ = _small("pixels")
    tc = SMALL_TRAIN["pixels"]
    mc = motion_lib.MotionConfig(init_w=(0.1, -0.5, 0.3), w_lr_scale=0.0)
    fit = make_fit(TINY, tc, sweep.num_frames, sweep.image_shape, motion=mc)
    st, _ = run_fit(fit, data, jax.random.PRNGKey(4), Hyper.from_config(tc, mc), progress=False)
    np.testing.assert_array_equal(np.asarray(st.params["motion"]["w"]), np.float32([0.1, -0.5, 0.3]))
    assert np.abs(np.asarray(st.params["motion"]["delta"])).max() > 1e-4
    with pytest.raises(ValueError, match="w_lr_scale"):
        motion_lib.MotionConfig(w_lr_scale=-1.0)


def test_w_prior_penalty_by_hand_and_off_by_default():
    p = {"w": jnp.array([0.5, -1.0, 0.5])}
    assert float(motion_lib.w_prior_penalty(p, motion_lib.MotionConfig())) == 0.0
    got = motion_lib.w_prior_penalty(p, motion_lib.MotionConfig(init_w=(0.0, -0.8, 0.6), w_prior=2.0))
    assert float(got) == pytest.approx(2.0 * (0.25 + 0.04 + 0.01))
    assert float(motion_lib.w_prior_penalty(p, motion_lib.MotionConfig(w_prior=1.0))) == pytest.approx(1.5)
    with pytest.raises(ValueError, match="w_prior"):
        motion_lib.MotionConfig(w_prior=float("inf"))
