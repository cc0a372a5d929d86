"""PLUS's automatic output grid on synthetic sweeps whose extents sit at voxel boundaries.

Expected integers are worked out by hand from IGSIO's ``SetOutputExtentFromFrameList`` /
``AddImageToExtent`` (see ``inrjax/baselines/compounding/output_grid.py``); ``_igsio`` re-states that C++
in plain Python as a second, independent check.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from inrjax.baselines import compounding as C
from inrjax.baselines.compounding import output_grid as E

H, W = 11, 21  # image rows, columns: pixel x in 0..20, y in 0..10
EPS = 1e-6


def _igsio(Ts, shape, spacing, clip_origin=(0, 0), clip_size=(0, 0), rule="current"):
    """Plain re-statement of vtkIGSIOVolumeReconstructor (legacy: pre-2018 rounding + row quirk)."""
    h, w = shape
    minX, maxX, minY, maxY = 0, w - 1, 0, h - 1  # frameExtent
    if clip_size[0] > 0 and clip_size[1] > 0:
        minX = max(minX, clip_origin[0])
        maxX = min(maxX, clip_origin[0] + clip_size[0])
        minY = max(minY, clip_origin[1])
        maxY = min(maxY, clip_origin[1] + clip_size[1])
        if rule == "legacy":
            maxY = clip_origin[1] + clip_size[1]
    ext = [math.inf, -math.inf] * 3
    for T in Ts:
        for cx, cy in ((minX, minY), (minX, maxY), (maxX, minY), (maxX, maxY)):
            for a in range(3):
                v = T[a][0] * cx + T[a][1] * cy + T[a][2] * 0 + T[a][3] * 1
                ext[2 * a] = min(ext[2 * a], v)
                ext[2 * a + 1] = max(ext[2 * a + 1], v)
    if rule == "legacy":
        origin = [ext[0], ext[2], ext[4]]
        top = [int((ext[2 * d + 1] - ext[2 * d]) / spacing[d]) for d in range(3)]
    else:
        origin = [math.floor(ext[2 * d] / spacing[d]) * spacing[d] for d in range(3)]
        top = [int(math.ceil((ext[2 * d + 1] - origin[d]) / spacing[d])) for d in range(3)]
    return tuple(origin), tuple(t + 1 for t in top)


def _frame(x0, ax, y0, by, z):
    """Pixel (x, y) -> world (x0 + ax x, y0 + by y, z) mm."""
    T = np.diag([ax, by, 1.0, 1.0])
    T[:3, 3] = (x0, y0, z)
    return T


def _sweep(sign):
    """Two frames whose far corners land ``sign * EPS`` mm beyond a voxel boundary.

    x: 0.25 + 20 ax = 10 + s EPS      (spacing 1.0: a boundary of the origin-0 lattice)
    y: -0.3 + 10 by = 4.5 + s EPS     (spacing 0.5)
    z: frames at 1.0 and 3.0 + s EPS  (spacing 1.0)
    """
    ax = (9.75 + sign * EPS) / 20
    by = (4.8 + sign * EPS) / 10
    return np.stack([_frame(0.25, ax, -0.3, by, 1.0), _frame(0.25, ax, -0.3, by, 3.0 + sign * EPS)])


SPACING = (1.0, 0.5, 1.0)


@pytest.mark.parametrize(
    "rule,sign,want_origin,want_dims",
    [
        # current: origin = floor(min / s) s = (0.0, -0.5, 1.0);
        #   x: ceil((10 - EPS - 0) / 1) = 10 -> 11;  y: ceil((4.5 - EPS + 0.5) / 0.5) = ceil(9.999998) = 10 -> 11;
        #   z: ceil((3 - EPS - 1) / 1) = 2 -> 3
        ("current", -1, (0.0, -0.5, 1.0), (11, 11, 3)),
        # x: ceil(10.000001) = 11 -> 12;  y: ceil(10.000002) = 11 -> 12;  z: ceil(2.000001) = 3 -> 4
        ("current", +1, (0.0, -0.5, 1.0), (12, 12, 4)),
        # legacy: origin = min = (0.25, -0.3, 1.0); dims = int(size / s) + 1:
        #   x: int(9.75 - EPS) = 9 -> 10;  y: int((4.8 - EPS) / 0.5) = int(9.599998) = 9 -> 10;
        #   z: int(2 - EPS) = 1 -> 2
        ("legacy", -1, (0.25, -0.3, 1.0), (10, 10, 2)),
        # x: int(9.750001) = 9 -> 10;  y: int(9.600002) = 9 -> 10;  z: int(2.000001) = 2 -> 3
        ("legacy", +1, (0.25, -0.3, 1.0), (10, 10, 3)),
    ],
)
def test_rules_at_voxel_boundaries(rule, sign, want_origin, want_dims):
    Ts = _sweep(sign)
    origin, dims = E.plus_output_grid(Ts, np.ones(2, bool), (H, W), SPACING, rule=rule)
    assert dims == want_dims
    # current: the origin is a multiple of the spacing, exactly; legacy: the corner, to round-off
    assert origin == pytest.approx(want_origin, rel=0, abs=0 if rule == "current" else 1e-12)
    assert (origin, dims) == _igsio(Ts, (H, W), SPACING, rule=rule)


def test_legacy_size_boundary_and_invalid_frames_skipped():
    # legacy crosses where the *size* crosses: x size 20 ax = 10 -/+ EPS -> int 9 / 10 -> 10 / 11 voxels
    for sign, nx in ((-1, 10), (+1, 11)):
        T = _frame(0.25, (10 + sign * EPS) / 20, 0.0, 0.1, 0.0)
        far = _frame(500.0, 1.0, 0.0, 1.0, 0.0)  # invalid: must not widen the box
        _, dims = E.plus_output_grid(np.stack([T, far]), np.array([True, False]), (H, W), (1, 1, 1), rule="legacy")
        assert dims == (nx, 2, 1)  # y: int(10 * 0.1 / 1) = 1 -> 2 (float: 10 * 0.1 == 1.0)
    with pytest.raises(ValueError, match="no valid frame"):
        E.plus_output_grid(np.stack([T]), np.array([False]), (H, W), (1, 1, 1))


def test_clip_rectangle_inside_the_image():
    # clip origin (2, 3), size (10, 5): corners x 2..12, y 3..8 (both rules, inside the image).
    # pixel -> world (0.51 x - 0.01, 0.51 y + 0.01, 0): x 1.01..6.11, y 1.54..4.09; spacing 0.5
    T = _frame(-0.01, 0.51, 0.01, 0.51, 0.0)
    clip = dict(clip_origin=(2, 3), clip_size=(10, 5))
    origin, dims = E.plus_output_grid(T[None], np.ones(1, bool), (H, W), (0.5,) * 3, rule="current", **clip)
    # origin floor(1.01/0.5)*0.5 = 1.0, floor(1.54/0.5)*0.5 = 1.5, 0;
    # x: ceil((6.11 - 1.0)/0.5) = ceil(10.22) = 11 -> 12;  y: ceil((4.09 - 1.5)/0.5) = ceil(5.18) = 6 -> 7
    assert dims == (12, 7, 1)
    np.testing.assert_allclose(origin, (1.0, 1.5, 0.0))
    origin, dims = E.plus_output_grid(T[None], np.ones(1, bool), (H, W), (0.5,) * 3, rule="legacy", **clip)
    # x: int(5.1 / 0.5) = 10 -> 11;  y: int(2.55 / 0.5) = 5 -> 6
    assert dims == (11, 6, 1)
    np.testing.assert_allclose(origin, (1.01, 1.54, 0.0))
    for rule in ("current", "legacy"):
        assert E.plus_output_grid(T[None], np.ones(1, bool), (H, W), (0.5,) * 3, rule=rule, **clip) == _igsio(
            [T], (H, W), (0.5,) * 3, rule=rule, **clip
        )


def test_clip_rectangle_larger_than_the_image():
    # clip (0, 0) + (21, 11) on a 21 x 11 image: current clamps to x 0..20, y 0..10;
    # legacy keeps the last row at 0 + 11 (the reference-volume quirk), x still clamped to 20.
    assert E.frame_corners((H, W), (0, 0), (21, 11), "current").tolist() == [[0, 0], [0, 10], [20, 0], [20, 10]]
    assert E.frame_corners((H, W), (0, 0), (21, 11), "legacy").tolist() == [[0, 0], [0, 11], [20, 0], [20, 11]]
    assert E.frame_corners((H, W), (5, 5), (0, 3), "legacy").tolist() == [[0, 0], [0, 10], [20, 0], [20, 10]]  # no clip
    T = _frame(0.0, 1.0, 0.0, 1.0, 0.0)
    _, cur = E.plus_output_grid(T[None], np.ones(1, bool), (H, W), (1, 1, 1), (0, 0), (21, 11), "current")
    _, leg = E.plus_output_grid(T[None], np.ones(1, bool), (H, W), (1, 1, 1), (0, 0), (21, 11), "legacy")
    assert cur == (21, 11, 1) and leg == (21, 12, 1)  # ceil(20) + 1, ceil(10) + 1; int(20) + 1, int(11) + 1


def _fan_sweep(sign):
    """Frames rotated 90 deg about x (pixel y -> world -z) with a 60-degree fan drawn on them.

    Fan: origin pixel (10, 0), angles -30..30 deg, radius 8 px, pixel 0.5 mm. Its extreme points:
    arc tip (10, 8), arc ends (10 -/+ 4, 6.93), apex (10, 0); image corners x 0..20, y 0..10.
    Pixel -> world: (0.5 x + x0, 0, -0.5 y); x0 puts the arc end x = 14 at 7.0 + s EPS mm,
    the image's right edge x = 20 at 10.0 + s EPS mm.
    """
    x0 = 7.0 + sign * EPS - 0.5 * 14
    T = np.array([[0.5, 0, 0, x0], [0, 0, -1, 0.0], [0, -0.5, 0, 0.0], [0, 0, 0, 1.0]])
    T2 = T.copy()
    T2[1, 3] = 2.0
    return np.stack([T, T2])


@pytest.mark.parametrize("sign", [-1, +1])
def test_fan_mask_does_not_change_the_grid(sign):
    # PLUS's AddImageToExtent reads only the (clipped) frame extent, never the fan: the grid is
    # that of the image corners, x from x0 = sign*EPS to 10 + sign*EPS, y 0..2, z -5..0 (spacing 1).
    # current: origin floor(-EPS) = -1 / floor(+EPS) = 0; x: ceil(10 - EPS + 1) = 11 -> 12 or
    #   ceil(10 + EPS - 0) = 11 -> 12; y: ceil(2) = 2 -> 3; z: origin -5, ceil(5) = 5 -> 6.
    # A rule on the fan's points (arc ends x 3 .. 7 mm + sign*EPS, arc tip z -4) would give 6 x 3 x 5 voxels.
    Ts = _fan_sweep(sign)
    fan = dict(fan_angles_deg=(-30.0, 30.0), fan_origin_px=(10.0, 0.0), fan_radius_stop_px=8.0)
    opts = C.CompoundingOptions(output_spacing=(1.0,) * 3, extent_rule="current", **fan)
    g = C.auto_grid(Ts, np.ones(2, bool), (H, W), opts)
    assert g.shape == (12, 3, 6)
    assert g.origin_mm == ((-1.0 if sign < 0 else 0.0), 0.0, -5.0)
    assert (g.origin_mm, g.shape) == _igsio(Ts, (H, W), (1.0,) * 3)
    plain = C.CompoundingOptions(output_spacing=(1.0,) * 3, extent_rule="current")
    no_fan = C.auto_grid(Ts, np.ones(2, bool), (H, W), plain)
    assert (no_fan.origin_mm, no_fan.shape) == (g.origin_mm, g.shape)
    # legacy: origin = min = (sign*EPS, 0, -5); x: int(10) = 10 -> 11; y: int(2) -> 3; z: int(5) -> 6
    leg = C.auto_grid(Ts, np.ones(2, bool), (H, W), C.CompoundingOptions(output_spacing=(1.0,) * 3, **fan))
    assert leg.shape == (11, 3, 6)
    assert (leg.origin_mm, leg.shape) == _igsio(Ts, (H, W), (1.0,) * 3, rule="legacy")


def test_auto_grid_passes_the_clip_rectangle_and_rule():
    T = _frame(-0.01, 0.51, 0.01, 0.51, 0.0)[None]
    opts = C.CompoundingOptions(output_spacing=(0.5,) * 3, clip_rectangle_origin=(2, 3), clip_rectangle_size=(10, 5),
                                extent_rule="current")
    g = C.auto_grid(T, np.ones(1, bool), (H, W), opts)
    assert g.shape == (12, 7, 1) and g.origin_mm == pytest.approx((1.0, 1.5, 0.0))
    with pytest.raises(ValueError, match="extent rule"):
        E.plus_output_grid(T, np.ones(1, bool), (H, W), (1, 1, 1), rule="newest")
