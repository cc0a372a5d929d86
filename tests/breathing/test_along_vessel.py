"""The breathing shift of the anatomy from the images: recovered on an analytic sweep through a
textured rest anatomy that moves along the vessel and in depth; reported uninformative where
nothing changes along the vessel."""

import numpy as np
import pytest

from inrjax.breathing.along_vessel import estimate_along_vessel, rest_depth_bands, sweep_axis

_WAVES = [((0.0, 2 * np.pi / 9.0, 2 * np.pi / 13.0), 0.3), ((0.0, -2 * np.pi / 14.0, 2 * np.pi / 7.0), 1.1),
          ((2 * np.pi / 11.0, 2 * np.pi / 6.0, 0.0), 2.0), ((0.0, 0.0, 2 * np.pi / 10.0), 0.7)]


def _sweep(c_true: float, ap_true: float = 0.6, along: bool = True, n: int = 400, px: int = 48, seed: int = 0):
    """Transverse frames (1 mm pixels, ``u -> x``, ``v -> -z``) stepping 0.15 mm along +y at 10 Hz
    on a skin that rises by ``s(t)`` (a 4 s breath of 8 mm with an exhale plateau), the anatomy
    moved by ``s (0, c_true, ap_true)``. The rest anatomy is a sum of plane waves (without any
    along-``y`` component when ``along`` is false); a probe-fixed bright wall fills the top
    quarter; each frame has its own noise. Labels: a disc (the aorta) in the centre."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 10.0
    s = 8.0 * np.sin(np.pi * t / 4.0) ** 4
    y = 0.15 * np.arange(n)
    v, u = np.mgrid[0:px, 0:px].astype(np.float64)
    x_rest = (u - (px - 1) / 2.0)[None]
    z_rest = (s[:, None, None] - v[None]) - ap_true * s[:, None, None]
    y_rest = (y - c_true * s)[:, None, None] + 0.0 * v[None]
    img = np.full((n, px, px), 0.5)
    for (kx, ky, kz), phase in _WAVES:
        img += 0.1 * np.sin(kx * x_rest + (ky if along else 0.0) * y_rest + kz * z_rest + phase)
    img[:, : px // 4] = 0.9
    img += rng.normal(0.0, 0.05, img.shape)
    labels = (np.hypot(u - (px - 1) / 2.0, v - (px - 1) / 2.0) <= 8.0)[None].repeat(n, 0).astype(np.int32)
    W_T_I = np.tile(np.eye(4), (n, 1, 1))
    W_T_I[:, :3, 0], W_T_I[:, :3, 1], W_T_I[:, :3, 2] = [1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]
    W_T_I[:, 1, 3], W_T_I[:, 2, 3] = y, s
    return img.astype(np.float32), labels, W_T_I, s


@pytest.mark.parametrize("c_true", [-0.8, 0.5])
def test_recovers_the_shift_along_the_vessel_and_in_depth(c_true):
    frames, labels, W_T_I, s = _sweep(c_true)
    est = estimate_along_vessel(frames, labels, W_T_I, s)
    np.testing.assert_allclose(est.axis, [0.0, 1.0, 0.0], atol=1e-3)
    assert est.informative and est.gain > 0.3, est.gain
    assert est.c == pytest.approx(c_true, abs=0.1)
    assert est.ap == pytest.approx(0.6, abs=0.1)
    np.testing.assert_allclose(est.w, [0.0, est.c, est.ap], atol=1e-3)


def test_nothing_along_the_vessel_is_not_informative():
    frames, labels, W_T_I, s = _sweep(-0.8, along=False)
    est = estimate_along_vessel(frames, labels, W_T_I, s)
    assert not est.informative and est.gain < 0.1, (est.gain, est.c)
    np.testing.assert_array_equal(est.w, np.zeros(3))


def test_rest_depth_bands_follow_the_shift_exactly():
    """A frame whose rows are ``v`` and a copy shifted by 2.5 rows (and told so) give equal bands."""
    v = np.arange(40, dtype=np.float64)
    frame = np.repeat((np.sin(v / 3.0) + v / 40.0)[:, None], 16, 1)
    W_T_I = np.tile(np.eye(4), (2, 1, 1))
    W_T_I[:, :3, 1] = [0.0, 0.0, -1.0]
    shifted = np.repeat((np.sin((v + 2.5) / 3.0) + (v + 2.5) / 40.0)[:, None], 16, 1)  # anatomy 2.5 mm shallower
    f = rest_depth_bands(np.stack([frame, shifted]), W_T_I, np.array([[0.0, 0, 0], [0, 0, 2.5]]), bands=4, columns=2)
    np.testing.assert_allclose(f[1], f[0], atol=0.02)  # linear interpolation of a smooth profile
    f_wrong = rest_depth_bands(np.stack([frame, shifted]), W_T_I, np.zeros((2, 3)), bands=4, columns=2)
    assert np.abs(f_wrong[1] - f_wrong[0]).max() > 0.1


def test_bad_input_is_named():
    frames, labels, W_T_I, s = _sweep(-0.8, n=40)
    with pytest.raises(ValueError, match="same 40 frames"):
        estimate_along_vessel(frames, labels, W_T_I[:-1], s)
    with pytest.raises(ValueError, match="same 40 frames"):
        estimate_along_vessel(frames[:, :-1], labels, W_T_I, s)
    with pytest.raises(ValueError, match="aorta mask"):
        estimate_along_vessel(frames, np.zeros_like(labels), W_T_I, s)
    with pytest.raises(ValueError, match="must contain 0"):
        estimate_along_vessel(frames, labels, W_T_I, s, grid=[-1.0, -0.5])
    with pytest.raises(ValueError, match="does not vary"):
        estimate_along_vessel(frames, labels, W_T_I, np.zeros_like(s))
    with pytest.raises(ValueError, match="same place"):
        sweep_axis(np.tile(np.eye(4), (3, 1, 1)))


def test_motion_starts_from_an_informative_estimate_only():
    from types import SimpleNamespace

    from inrjax.inr.motion import MotionConfig
    from inrjax.inr.motion_start import starting_motion

    cfg = MotionConfig(along_vessel=True)
    for along, informative in ((True, True), (False, False)):
        frames, labels, W_T_I, s = _sweep(-0.8, along=along)
        sweep = SimpleNamespace(frames=frames, labels=labels, W_T_I=W_T_I)
        got, est = starting_motion(cfg, sweep, s, np.ones(len(s), bool))
        assert est["motion_along_vessel_used"] is informative
        if informative:
            want = (0.0, est["motion_along_vessel_c"], est["motion_along_vessel_ap"])
            assert got.init_w == pytest.approx(want, abs=1e-3)
            assert est["motion_init_w"] == pytest.approx(want, abs=1e-3)
        else:
            assert got.init_w is None and got.w_prior == 0.0 and est["motion_init_w"] is None


def test_motion_starts_from_zero_where_no_estimate_can_be_made(caplog):
    """No aorta masks (a PLUS sweep has no labels): a warning, ``w`` starts at 0, nothing estimated."""
    from types import SimpleNamespace

    from inrjax.inr.motion import MotionConfig
    from inrjax.inr.motion_start import starting_motion

    cfg = MotionConfig(along_vessel=True)
    frames, labels, W_T_I, s = _sweep(-0.8, n=40)
    sweep = SimpleNamespace(frames=frames, labels=np.zeros_like(labels), W_T_I=W_T_I)
    with caplog.at_level("WARNING"):
        got, est = starting_motion(cfg, sweep, s, np.ones(len(s), bool))
    assert est == {} and got.init_w is None and got.w_prior == 0.0 and "aorta mask" in caplog.text
