"""Temporal calibration: images shifted against poses (SLERP, linear), and the offset estimated from the
consistency of overlapping frames."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from inrjax.data import calibration, pose_chain, synthetic, temporal
from inrjax.types import Sweep, SweepError


def _probe_poses(t):
    """Back and forth along the tube (y, 4 s period) and sideways (x, 1.3 s), tilting a little."""
    y = 20 * np.sin(np.pi * t / 2.0)
    x = 5 * np.sin(2 * np.pi * t / 1.3)
    R = Rotation.from_rotvec(np.stack([0.05 * np.sin(t), np.zeros_like(t), np.zeros_like(t)], -1)).as_matrix()
    return pose_chain.rigid(R @ synthetic.R_W_P_DOWN, np.stack([x, y, np.zeros_like(y)], -1))


def _sweep(latency_s, n=160, rate_hz=20.0, size=48):
    """Frames of the analytic tube imaged at the tracker's time ``t + latency_s``, poses recorded at ``t``."""
    geom = synthetic.default_geometry(size, size)
    P_T_I = calibration.probe_T_image(geom)
    t = np.arange(n) / rate_hz
    pts = synthetic.frame_world_points(_probe_poses(t + latency_s) @ P_T_I, size, size)
    frames = (synthetic.TubePhantom(radius_mm=8.0).intensity(pts) * calibration.fan_mask(geom)).astype(np.float32)
    return Sweep(frames=frames, labels=np.zeros(frames.shape, np.int32), W_T_I=_probe_poses(t) @ P_T_I,
                 P_T_I=P_T_I, timestamps=t, valid=np.ones(n, bool), geometry=geom)


def test_shift_interpolates_between_tracker_samples():
    s = _sweep(0.0, n=40)
    half = temporal.shift_images(s, 0.025)  # half-way between 20 Hz samples
    W_T_P = s.W_T_P
    for i in (3, 17):
        r = Rotation.from_matrix(W_T_P[[i, i + 1], :3, :3])
        mid = (r[0] * Rotation.from_rotvec(0.5 * (r[0].inv() * r[1]).as_rotvec())).as_matrix()
        np.testing.assert_allclose(half.W_T_P[i, :3, :3], mid, atol=1e-9)
        np.testing.assert_allclose(half.W_T_P[i, :3, 3], 0.5 * (W_T_P[i, :3, 3] + W_T_P[i + 1, :3, 3]), atol=1e-9)
    assert not half.valid[-1] and half.valid[:-1].all()  # past the last tracker sample
    assert half.metadata["time_offset_s"] == pytest.approx(0.025)
    np.testing.assert_allclose(temporal.shift_images(s, 0.1).W_T_I[:-2], s.W_T_I[2:], atol=1e-9)  # 2 samples
    with pytest.raises(SweepError, match="not finite"):
        temporal.shift_images(s, float("nan"))


def test_an_injected_40_ms_latency_is_recovered_within_10_ms():
    s = _sweep(0.040)
    mask = calibration.fan_mask(s.geometry)
    found = temporal.estimate_time_offset(s, mask)
    assert abs(found["time_offset_s"] - 0.040) < 0.010, found
    assert found["time_offset_contrast"] > 1.0 and not found["time_offset_at_edge"]
    # applied, the estimate leaves nothing to find
    fixed = temporal.estimate_time_offset(temporal.shift_images(s, found["time_offset_s"]), mask, max_offset_s=0.05)
    assert abs(fixed["time_offset_s"]) < 0.010, fixed


def test_a_constant_velocity_sweep_leaves_the_offset_unobservable():
    """Every frame shifts alike along a straight uniform tube: the curve is flat (contrast near 0)."""
    sweep, _ = synthetic.tube_sweep(num_frames=60, length_mm=60.0, geometry=synthetic.default_geometry(32, 32),
                                    phantom=synthetic.TubePhantom(sway_mm=0.0))
    found = temporal.estimate_time_offset(sweep, calibration.fan_mask(sweep.geometry), max_offset_s=0.1, step_s=0.05)
    informative = temporal.estimate_time_offset(_sweep(0.0, n=80), calibration.fan_mask(synthetic.default_geometry(48, 48)),
                                                max_offset_s=0.1, step_s=0.05)
    assert found["time_offset_contrast"] < 0.1 * informative["time_offset_contrast"], (found, informative)
