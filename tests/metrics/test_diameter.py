"""Aneurysm diameter on analytic bulged tubes: error < 0.5 mm, straight and curved."""

import numpy as np

from inrjax.mesh import LabelVolume, marching_cubes
from inrjax.metrics import centreline, diameter_error, max_diameter
from inrjax.metrics.cross_section import MeshSlicer, section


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
    sl = MeshSlicer(mesh.to_trimesh())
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


def noisy_tube(radius_mm, noise_mm, seed=0, semi_axes=None):
    """Straight tube along y (120 mm, capped) whose wall is displaced radially by smooth random
    bumps of RMS ``noise_mm`` (angular orders 6-24, 4-15 mm along the tube), or, with
    ``semi_axes=(a, b)``, an elliptic tube without noise."""
    from tests.metrics.conftest import tube_mesh

    s = np.linspace(0, 120, 241)
    c = np.stack([np.zeros_like(s), s, np.zeros_like(s)], -1)
    m = tube_mesh(c, np.tile([0.0, 1.0, 0.0], (len(s), 1)), np.full(len(s), radius_mm), n_theta=128)
    v = m.vertices.copy()
    ring = slice(0, len(s) * 128)  # the caps' two centre vertices stay on the axis
    th = np.arctan2(v[ring, 2], v[ring, 0])
    if semi_axes is not None:
        a, b = semi_axes
        v[ring, 0], v[ring, 2] = a * np.cos(th), b * np.sin(th)
    else:
        rng = np.random.default_rng(seed)
        bump = np.zeros(len(th))
        for _ in range(40):
            k, lam = rng.integers(6, 25), rng.uniform(4.0, 15.0)
            bump += np.cos(k * th + rng.uniform(0, 2 * np.pi)) * np.cos(2 * np.pi * v[ring, 1] / lam + rng.uniform(0, 2 * np.pi))
        bump *= noise_mm / bump.std()
        v[ring, 0] += bump * np.cos(th)
        v[ring, 2] += bump * np.sin(th)
    return type(m)(v, m.faces)


def test_caliper_maximum_reads_surface_noise_as_width_and_the_moment_ellipse_does_not():
    # A 50 mm tube with 0.3 mm RMS wall noise (the INR meshes' surface error is ASSD 0.3-0.4
    # mm): the maximum caliper over all sections is an extreme value of the noise, about
    # +1 mm; the moment ellipse averages the bumps.
    r = max_diameter(noisy_tube(25.0, 0.3))
    assert r["max_diameter_mm"] - 50.0 > 0.6
    assert abs(r["max_ellipse_major_mm"] - 50.0) < 0.2
    clean = max_diameter(noisy_tube(25.0, 0.0))
    assert abs(clean["max_diameter_mm"] - 50.0) < 0.05 and abs(clean["max_ellipse_major_mm"] - 50.0) < 0.05


def test_moment_ellipse_of_an_elliptic_tube_is_its_major_axis():
    r = max_diameter(noisy_tube(25.0, 0.0, semi_axes=(27.0, 20.0)))
    np.testing.assert_allclose(r["max_diameter_mm"], 54.0, atol=0.05)
    np.testing.assert_allclose(r["max_ellipse_major_mm"], 54.0, atol=0.1)


def test_moment_ellipse_axes_of_a_rectangle():
    # A w x h rectangle has second moments w^2/12 and h^2/12: axes 4 sqrt(w^2/12) = 2w/sqrt(3).
    from inrjax.metrics.cross_section import moment_ellipse_axes

    poly = np.array([[0.0, 0.0], [6.0, 0.0], [6.0, 2.0], [0.0, 2.0]]) @ np.array([[0.6, 0.8], [-0.8, 0.6]])
    np.testing.assert_allclose(moment_ellipse_axes(poly), [12 / np.sqrt(3), 4 / np.sqrt(3)], rtol=1e-9)
    np.testing.assert_allclose(moment_ellipse_axes(poly[::-1]), [12 / np.sqrt(3), 4 / np.sqrt(3)], rtol=1e-9)
