"""Convex-probe calibration (paper eq. 2) and the pose chain (eq. 1)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from inrjax.data import calibration, pose_chain
from inrjax.types import ProbeGeometry

GEOM = ProbeGeometry(kind="convex", width_px=129, height_px=101, depth_mm=100.0,
                     opening_angle_rad=np.deg2rad(70.0), radius_mm=50.0)


def test_paper_eq2_extent():
    w, h = calibration.convex_extent_mm(GEOM)
    R = 150.0
    assert np.isclose(w, 2 * R * np.sin(np.deg2rad(35.0)))
    assert np.isclose(h, 50.0 - 50.0 * np.cos(np.deg2rad(35.0)))


def test_centre_column_on_axis_and_bottom_row_at_depth():
    cu = (GEOM.width_px - 1) / 2
    top, bottom = calibration.pixels_to_probe(GEOM, np.array([[cu, 0.0], [cu, GEOM.height_px - 1.0]]))
    _, h = calibration.convex_extent_mm(GEOM)
    np.testing.assert_allclose(top, [0.0, 0.0, -h], atol=1e-9)
    np.testing.assert_allclose(bottom, [0.0, 0.0, GEOM.depth_mm], atol=1e-9)
    # The image's outer columns span the fan's full width w.
    w, _ = calibration.convex_extent_mm(GEOM)
    left, right = calibration.pixels_to_probe(GEOM, np.array([[0.0, 50.0], [GEOM.width_px - 1.0, 50.0]]))
    np.testing.assert_allclose([left[0], right[0]], [-w / 2, w / 2], atol=1e-9)


def test_fan_mask_matches_geometry():
    mask = calibration.fan_mask(GEOM)
    cu = (GEOM.width_px - 1) // 2
    _, h = calibration.convex_extent_mm(GEOM)
    _, sz = calibration.pixel_spacing_mm(GEOM)
    v_face = int(np.ceil(h / sz))  # first row below the transducer face on the axis
    assert mask[v_face, cu] and mask[-1, cu]
    assert not mask[0, cu]  # the top row on the axis lies above the curved face (z = -h < 0)
    assert not mask[0, 0] and not mask[-1, 0]  # corners outside the sector
    # The deepest corners of the sector: angle theta/2 at radius R from the apex.
    R, half = GEOM.depth_mm + GEOM.radius_mm, GEOM.opening_angle_rad / 2
    corner = np.array([R * np.sin(half), 0.0, R * np.cos(half) - GEOM.radius_mm])
    u, v, _ = calibration.probe_to_pixels(GEOM, corner)
    assert np.isclose(u, GEOM.width_px - 1, atol=1e-6)
    assert mask[int(round(v)), int(round(u))]


@settings(max_examples=50, deadline=None)
@given(u=st.floats(0, 128), v=st.floats(0, 100))
def test_pixel_probe_inverse(u, v):
    p = calibration.pixels_to_probe(GEOM, np.array([u, v]))
    back = calibration.probe_to_pixels(GEOM, p)
    np.testing.assert_allclose(back, [u, v, 0.0], atol=1e-9)
    assert abs(p[1]) < 1e-12  # in-plane pixels have zero elevation


def test_linear_probe():
    g = ProbeGeometry(kind="linear", width_px=256, height_px=512, depth_mm=140.0, width_mm=80.0)
    T = calibration.probe_T_image(g)
    np.testing.assert_allclose(pose_chain.apply(T, [127.5, 511.0, 0.0]), [0.0, 0.0, 140.0], atol=1e-9)
    assert calibration.fan_mask(g).all()
    assert np.linalg.det(T[:3, :3]) > 0


def test_pose_chain_eq1():
    rng = np.random.default_rng(1)
    R1 = pose_chain.rotation_about(rng.normal(size=3), 0.7)
    R2 = pose_chain.rotation_about(rng.normal(size=3), -1.1)
    W_T_E = pose_chain.rigid(R1, [400.0, 10.0, 300.0])
    E_T_P = pose_chain.rigid(R2, [0.0, 0.0, 150.0])
    P_T_I = calibration.probe_T_image(GEOM)
    W_T_I = pose_chain.image_to_world(W_T_E, E_T_P, P_T_I)
    cu = (GEOM.width_px - 1) / 2
    # Pixel on the axis at depth d lies d mm along the probe's z axis from the tip.
    tip = pose_chain.apply(W_T_E @ E_T_P, np.zeros(3))
    z_axis = (W_T_E @ E_T_P)[:3, 2]
    np.testing.assert_allclose(pose_chain.apply(W_T_I, [cu, GEOM.height_px - 1, 0]), tip + 100.0 * z_axis, atol=1e-9)
    np.testing.assert_allclose(pose_chain.rigid_inverse(W_T_E) @ W_T_E, np.eye(4), atol=1e-12)
