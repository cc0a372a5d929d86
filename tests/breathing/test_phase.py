"""Exhale selection on synthetic AP-height traces with known minima (exact indices), and the breathing state."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal

from inrjax.breathing.exhale_minima import BreathingPhaseError, NoExhaleMinimaError, ap_height_mm, exhale_minima
from inrjax.breathing.phase import button_mask, exhale_mask, phase_mask
from inrjax.breathing.state import breathing_state_mm
from inrjax.data import synthetic

FS_HZ = 10.0


def make_trace(seed, n_cycles=6, period_s=4.0, jitter=0.25, amp_mm=8.0, noise_mm=0.0, trend=True, n=2):
    """AP height ``[N]`` with exhale minima at known sample indices.

    Each cycle has its own period (``jitter`` fraction), Lujan shape ``amp (1 - cos^2n)``
    with its zero exactly on the minimum sample; the trend is a curved abdomen (a 12 mm
    bump plus a slope) as the robot moves 120 mm craniocaudally.
    """
    rng = np.random.default_rng(seed)
    gaps = np.round(period_s * FS_HZ * (1 + jitter * rng.uniform(-1, 1, n_cycles))).astype(int)
    start = int(rng.integers(22, 30))  # at least half a cycle before the first exhale
    minima = start + np.concatenate([[0], np.cumsum(gaps)])
    N = minima[-1] + int(rng.integers(22, 30))
    i = np.arange(N)
    k = np.clip(np.searchsorted(minima, i, side="right") - 1, 0, len(gaps) - 1)
    h = amp_mm * (1 - np.cos(np.pi * (i - minima[k]) / gaps[k]) ** (2 * n))
    y = np.linspace(0, 120, N)
    if trend:
        h = h + 12 * np.exp(-(((y - 70) / 45) ** 2)) + 0.05 * y
    h = h + noise_mm * rng.standard_normal(N)
    return i / FS_HZ, h, minima


def test_regular_breathing_exact_minima():
    t = np.arange(200) / FS_HZ
    h = synthetic.breathing_offset_mm(t, 10.0, period_s=4.0)  # exhale at t = 0, 4, 8, ... s
    got = exhale_minima(h, t)
    np.testing.assert_array_equal(got, [40, 80, 120, 160])  # t = 0 is an edge, not a minimum


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.sampled_from([1, 2]), trend=st.booleans())
def test_period_jitter_and_trend_exact_minima(seed, n, trend):
    t, h, minima = make_trace(seed, n=n, trend=trend)
    np.testing.assert_array_equal(exhale_minima(h, t), minima)


@pytest.mark.parametrize("seed", range(8))
def test_kinematic_noise_exact_minima(seed):
    # 0.02 mm: the order of a robot's forward-kinematics noise.
    t, h, minima = make_trace(seed, noise_mm=0.02)
    np.testing.assert_array_equal(exhale_minima(h, t), minima)


@pytest.mark.parametrize("seed", range(8))
def test_tracker_noise_minima_within_two_frames(seed):
    # 0.3 mm: optical-tracker noise; the waveform is flat at exhale, so +-2 frames (0.2 s).
    t, h, minima = make_trace(seed, noise_mm=0.3, amp_mm=8.0)
    got = exhale_minima(h, t, smooth_s=0.3)
    assert got.shape == minima.shape
    assert np.abs(got - minima).max() <= 2


def test_trend_alone_would_fool_raw_argmin():
    # The trend moves the raw minima; the detrended ones are exact (the point of detrending).
    t, h, minima = make_trace(3, n=1, trend=True)
    raw, _ = signal.find_peaks(-h, distance=20)
    assert not np.array_equal(raw, minima)
    np.testing.assert_array_equal(exhale_minima(h, t), minima)


def test_window_mask_keeps_frames_around_minima():
    t, h, minima = make_trace(1)
    traj = np.stack([np.zeros_like(h), np.linspace(0, 100, h.size), h], -1)
    mask, got = exhale_mask(traj, t, half_window_s=0.2)
    np.testing.assert_array_equal(got, minima)
    expect = np.zeros(h.size, bool)
    for m in minima:
        expect[m - 2 : m + 3] = True  # 0.2 s at 10 Hz: two frames either side
    np.testing.assert_array_equal(mask, expect)


def test_flat_trace_raises_clear_error():
    t = np.arange(300) / FS_HZ
    h = -45.0 + 0.05 * np.random.default_rng(0).standard_normal(t.size)
    with pytest.raises(NoExhaleMinimaError, match="no exhale minimum"):
        exhale_minima(h, t)


def test_monotone_trend_raises():
    t = np.arange(300) / FS_HZ
    with pytest.raises(NoExhaleMinimaError):
        exhale_minima(0.002 * (t - 3.0) ** 3 + 2.0 * t, t)
    assert issubclass(NoExhaleMinimaError, ValueError)


def test_bad_input_errors():
    with pytest.raises(BreathingPhaseError, match="trajectory"):
        ap_height_mm(np.zeros((10, 2)))
    with pytest.raises(BreathingPhaseError, match="timestamps"):
        exhale_minima(np.zeros(10), np.r_[0.0, np.zeros(9)])
    with pytest.raises(BreathingPhaseError, match="never pressed"):
        button_mask(np.zeros(10, bool))
    with pytest.raises(BreathingPhaseError, match="no button"):
        button_mask(None)


def test_phase_mask_on_synthetic_sweep_selects_exhale_frames():
    sweep, _ = synthetic.tube_sweep(num_frames=120, length_mm=96.0, breathing_mm=6.0)
    mask = phase_mask(sweep, "exhale", half_window_s=0.1)
    offset = synthetic.breathing_offset_mm(sweep.timestamps, 6.0)
    # Selected frames are near exhale (offset < 10% of amplitude); minima at t = 4, 8 s.
    assert mask.sum() == 2 * 3
    assert offset[mask].max() < 0.6
    sweep = sweep.replace(button=np.arange(120) % 10 < 3)
    np.testing.assert_array_equal(phase_mask(sweep, "button"), sweep.button)
    assert phase_mask(sweep, "none").all()


@pytest.mark.parametrize("seed", [0, 1])
def test_breathing_state_is_the_height_above_the_exhale_envelope(seed):
    t, h, minima = make_trace(seed, trend=True)
    breathing = make_trace(seed, trend=False)[1]  # the same cycles without the curved abdomen
    s, found = breathing_state_mm(np.stack([0 * h, 0 * h, h], -1), t)
    assert np.array_equal(found, minima)
    assert np.abs(s[minima]).max() < 1e-9  # 0 at every exhale end
    inner = slice(minima[0], minima[-1] + 1)
    # between the first and last exhale the envelope follows the 12 mm trend to a fraction of a mm
    assert np.abs(s[inner] - breathing[inner]).max() < 0.3
    assert np.abs(s - breathing).max() < 1.0  # and, continued linearly, beyond them


def test_breathing_state_without_minima_names_the_problem():
    t = np.arange(100) / FS_HZ
    flat = np.stack([np.zeros(100), np.linspace(0, 50, 100), np.full(100, 3.0)], -1)
    with pytest.raises(NoExhaleMinimaError, match="breathing state for the motion model: .*no exhale minimum"):
        breathing_state_mm(flat, t)
