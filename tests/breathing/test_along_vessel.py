"""The along-vessel breathing shift from the masks' calibre: recovered on an analytic tube
whose calibre changes along the sweep, reported uninformative on a uniform one."""

import numpy as np
import pytest

from inrjax.breathing.along_vessel import estimate_along_vessel, sweep_axis


def _sweep(c_true: float, bulge_mm: float, n: int = 400, px: int = 48):
    """Transverse frames stepping 0.15 mm along +y at 10 Hz through a tube of radius
    ``8 + bulge * exp(-((y - 30) / 8)^2 / 2)`` mm, the anatomy shifted along y by
    ``c_true * s(t)``, with ``s`` a 4 s Lujan-like breath of 8 mm (exhale plateau)."""
    t = np.arange(n) / 10.0
    s = 8.0 * np.sin(np.pi * t / 4.0) ** 4
    y = 0.15 * np.arange(n)
    y_rest = y - c_true * s
    r = 8.0 + bulge_mm * np.exp(-0.5 * ((y_rest - 30.0) / 8.0) ** 2)
    v, u = np.mgrid[0:px, 0:px] - (px - 1) / 2.0  # 1 mm pixels, tube centred
    labels = (np.hypot(u, v)[None] <= r[:, None, None]).astype(np.int32)
    W_T_I = np.tile(np.eye(4), (n, 1, 1))
    W_T_I[:, :3, 0], W_T_I[:, :3, 1] = [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]  # u -> x, v -> -z
    W_T_I[:, 1, 3] = y
    return labels, W_T_I, s


@pytest.mark.parametrize("c_true", [-0.8, 0.5])
def test_recovers_the_shift_where_the_calibre_changes(c_true):
    labels, W_T_I, s = _sweep(c_true, bulge_mm=6.0)
    est = estimate_along_vessel(labels, W_T_I, s)
    np.testing.assert_allclose(est.axis, [0.0, 1.0, 0.0], atol=1e-9)
    assert est.informative and est.gain > 0.3, est.gain
    assert est.c == pytest.approx(c_true, abs=0.1)
    np.testing.assert_allclose(est.w, [0.0, est.c, 0.0])


def test_uniform_tube_is_not_informative():
    labels, W_T_I, s = _sweep(-0.8, bulge_mm=0.0)
    est = estimate_along_vessel(labels, W_T_I, s)
    assert not est.informative and est.gain < 0.1
    np.testing.assert_array_equal(est.w, np.zeros(3))


def test_bad_input_is_named():
    labels, W_T_I, s = _sweep(-0.8, bulge_mm=6.0, n=40)
    with pytest.raises(ValueError, match="same 40 frames"):
        estimate_along_vessel(labels, W_T_I[:-1], s)
    with pytest.raises(ValueError, match="aorta mask"):
        estimate_along_vessel(np.zeros_like(labels), W_T_I, s)
    with pytest.raises(ValueError, match="must contain 0"):
        estimate_along_vessel(labels, W_T_I, s, grid=[-1.0, -0.5])
    with pytest.raises(ValueError, match="same place"):
        sweep_axis(np.tile(np.eye(4), (3, 1, 1)))


def test_pipeline_starts_the_motion_model_from_an_informative_estimate_only():
    from types import SimpleNamespace

    from inrjax import pipeline
    from inrjax.config import Config

    cfg = Config()
    cfg.breathing.mode, cfg.breathing.motion_along_vessel = "motion", True
    for bulge, informative in ((6.0, True), (0.0, False)):
        labels, W_T_I, s = _sweep(-0.8, bulge_mm=bulge)
        got, est = pipeline.start_along_vessel(cfg, SimpleNamespace(labels=labels, W_T_I=W_T_I), s,
                                               np.ones(len(s), bool))
        assert est.informative is informative
        if informative:
            np.testing.assert_allclose(got.breathing.motion_init_w, [0.0, est.c, 0.0])
            assert pipeline.motion_config(got).init_w == pytest.approx((0.0, est.c, 0.0))
        else:
            assert got.breathing.motion_init_w is None
