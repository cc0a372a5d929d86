"""Aneurysm diameter on analytic bulged tubes: error < 0.5 mm, straight and curved."""

import numpy as np

from inrjax.mesh import LabelVolume, marching_cubes
from inrjax.metrics import centreline, diameter_error, max_diameter
from inrjax.metrics.diameter import _Slicer, section


def cubes_mesh(sdf, half_width_mm, length_mm, sp=0.5):
    """Marching-cubes mesh of the label volume ``sigmoid(-8 sdf)`` on a 0.5 mm grid spanning
    ``|x|, |z| <= half_width_mm`` and ``0 <= y <= length_mm``; ``sdf(X, Y, Z)`` in mm."""
    x = np.arange(-half_width_mm, half_width_mm + sp, sp)
    y = np.arange(0, length_mm + sp, sp)
    X, Y, Z = np.meshgrid(x, y, x, indexing="ij")
    vol = LabelVolume(1 / (1 + np.exp(sdf(X, Y, Z) * 8.0)), np.array([x[0], y[0], x[0]]), np.full(3, sp), 1)
    return marching_cubes(vol)[0]


def test_straight_bulged_tube(straight_bulged_tube):
    mesh, truth = straight_bulged_tube
    r = max_diameter(mesh)
    assert abs(r["max_diameter_mm"] - truth) < 0.5
    np.testing.assert_allclose(r["location_mm"], [0.0, 60.0, -45.0], atol=1.0)  # the bulge centre
    np.testing.assert_allclose(np.nanmin(r["diameters_mm"]), 20.0, atol=0.1)  # the normal aorta
    assert not r["at_end"]


def test_curved_bulged_tube_uses_orthogonal_planes(curved_bulged_tube):
    mesh, truth = curved_bulged_tube
    err = diameter_error(mesh, truth)
    assert err["abs_diameter_error_mm"] < 0.5
    cl = centreline(mesh)
    # The centreline follows the 70 mm arc.
    # The centreline follows the 70 mm arc away from the capped ends (one radius).
    inner = (cl["s_mm"] > 8.0) & (cl["s_mm"] < cl["s_mm"][-1] - 8.0)
    np.testing.assert_allclose(np.hypot(cl["points"][inner, 0], cl["points"][inner, 1]), 70.0, atol=0.3)


def test_oblique_section_overstates_diameter(straight_bulged_tube):
    # Why orthogonal planes matter: a cut tilted by a from the tube's normal plane is an
    # ellipse of major axis 2R / cos(a).
    mesh, _ = straight_bulged_tube
    sl = _Slicer(mesh.to_trimesh())
    o = np.array([0.0, 12.0, -45.0])  # R = 10 mm here: the bulge is 48 mm away, 4 widths
    a = np.deg2rad(30.0)
    tilted = section(sl, o, np.array([0.0, np.cos(a), np.sin(a)]))
    straight = section(sl, o, np.array([0.0, 1.0, 0.0]))
    np.testing.assert_allclose(straight["diameter_mm"], 20.0, atol=0.05)
    np.testing.assert_allclose(tilted["diameter_mm"], 20.0 / np.cos(a), atol=0.1)


def test_diameter_of_marching_cubes_reconstruction():
    # End to end: analytic label volume of a bulged tube -> marching cubes -> diameter.
    mesh = cubes_mesh(lambda X, Y, Z: np.hypot(X, Z) - (6.0 + 3.0 * np.exp(-0.5 * ((Y - 30.0) / 7.0) ** 2)),
                      12, 60)  # max diameter 18 mm
    assert diameter_error(mesh, 18.0)["abs_diameter_error_mm"] < 0.5


def test_sweep_stopped_on_the_shoulder_is_flagged():
    # A bulge of max diameter 18 mm centred 25 mm beyond the cut at y = 50, rising over the
    # mesh's second half: its widest section lies at the cut end (2 (6 + 3 exp(-0.5 (25/20)^2))
    # = 14.75 mm at the cut; less inside the end margin), a lower bound of the true 18 mm.
    mesh = cubes_mesh(lambda X, Y, Z: np.hypot(X, Z) - (6.0 + 3.0 * np.exp(-0.5 * ((Y - 75.0) / 20.0) ** 2)),
                      12, 50)
    r = max_diameter(mesh)
    assert r["at_end"]
    assert 12.5 < r["max_diameter_mm"] < 14.8
    assert diameter_error(mesh, 18.0)["max_diameter_at_end"]


def test_eccentric_aneurysm_at_a_cut_end():
    # The sweep stopped inside an aneurysm: the reconstruction is cut flat through an
    # eccentric bulge (a sphere of radius 16 mm, centre 5 mm off the vessel axis, 14 mm from
    # the cut). The orthogonal section through the sphere's centre is its great circle, which
    # contains the vessel's (radius 9 mm): 32 mm. Near such a cut, tilted end sections once ate
    # the centreline back past the bulge (issue 10: -20.7 mm on V1).
    mesh = cubes_mesh(lambda X, Y, Z: np.minimum(np.hypot(X, Z) - 9.0,
                                                 np.sqrt((X - 5.0) ** 2 + (Y - 14.0) ** 2 + Z**2) - 16.0), 24, 80)
    r = max_diameter(mesh)
    assert abs(r["max_diameter_mm"] - 32.0) < 1.0
    np.testing.assert_allclose(r["location_mm"][1], 14.0, atol=3.0)
