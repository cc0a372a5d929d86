"""Per-slice convex hull boundaries and outward normals on analytic shapes."""

import numpy as np
import pytest

from inrjax.mesh import MeshingError, contour_points, hull_boundary, label_points, outward_normals


def test_hull_of_disk_points_is_the_circle():
    rng = np.random.default_rng(0)
    r = 5.0 * np.sqrt(rng.uniform(size=4000))
    a = rng.uniform(0, 2 * np.pi, 4000)
    pts = np.stack([r * np.cos(a), np.full_like(r, 3.0), r * np.sin(a)], -1)
    b = hull_boundary(pts, np.zeros(4000, int), sweep_axis=1)
    rad = np.hypot(b.points[:, 0], b.points[:, 2])
    assert rad.min() > 4.9 and rad.max() <= 5.0 + 1e-12  # hull vertices are the outermost points
    np.testing.assert_allclose(b.centroids_mm[0], [0.0, 3.0, 0.0], atol=0.02)
    np.testing.assert_allclose(b.radii_mm[0], 5.0, atol=0.05)  # the hull of samples is slightly inside
    r2 = hull_boundary(pts, np.zeros(4000, int), 1, resample_mm=0.3).points
    gaps = np.linalg.norm(np.diff(np.r_[r2, r2[:1]][:, [0, 2]], axis=0), axis=1)
    assert gaps.max() <= 0.3 + 1e-9 and np.allclose(r2[:, 1], 3.0)


def test_degenerate_slices_skipped_and_errors():
    pts = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [1, 1, 1], [0, 1, 1], [1, 1, 0]])
    b = hull_boundary(pts, np.array([0, 0, 0, 1, 1, 1, 1]), sweep_axis=1)  # slice 0 is collinear
    assert set(b.slice_ids) == {1} and np.isnan(b.centroids_mm[0]).all()
    with pytest.raises(MeshingError, match="no slice"):
        hull_boundary(pts[:3], np.zeros(3, int), 1)
    with pytest.raises(MeshingError, match="expected"):
        hull_boundary(pts, np.zeros(3, int), 1)


def test_subvoxel_contours_lie_on_sphere(sphere_case):
    R, sdf, vol = sphere_case
    pts, ids = contour_points(vol)
    assert np.abs(sdf(pts)).max() < 0.05
    vpts, _ = label_points(vol)
    assert sdf(vpts).max() <= 0  # voxel centres above 0.5 are inside


def test_normals_point_outward_on_sphere_including_caps(sphere_case):
    R, sdf, vol = sphere_case
    b = hull_boundary(*contour_points(vol), sweep_axis=1, resample_mm=0.5)
    n = outward_normals(b.points, b.slice_ids, b)
    truth = b.points / np.linalg.norm(b.points, axis=1, keepdims=True)
    cos = np.einsum("ni,ni->n", n, truth)
    assert cos.min() > 0  # every one outward
    assert np.median(cos) > 0.99
    caps = np.abs(b.points[:, 1]) > 0.9 * R
    assert caps.any() and cos[caps].min() > 0


def test_hull_excess_of_a_bumpy_cross_section_against_its_analytic_hull():
    """A tube whose cross-section is r(t) = R + a cos(k t): the per-slice hull spans the bumps, so
    its equivalent radius exceeds the region's by what SciPy's hull of the analytic curve gives;
    a round tube's excess is about 0."""
    from scipy.spatial import ConvexHull

    from inrjax.mesh.boundary import area_radii, contour_points, hull_boundary, hull_excess_mm
    from tests.mesh.conftest import volume_from_sdf

    R, a, k = 8.0, 1.0, 9
    t = np.linspace(0, 2 * np.pi, 20000, endpoint=False)
    curve = (R + a * np.cos(k * t))[:, None] * np.stack([np.cos(t), np.sin(t)], -1)
    want = np.sqrt(ConvexHull(curve).volume / np.pi) - np.sqrt(R**2 + a**2 / 2)  # area of r(t): pi (R^2 + a^2/2)
    assert want > 0.3  # the case is not trivial

    def bumpy(p):  # radial distance to r(t) in the x-z plane: an sdf near the boundary
        rho, th = np.linalg.norm(p[..., [0, 2]], axis=-1), np.arctan2(p[..., 2], p[..., 0])
        return rho - (R + a * np.cos(k * th))

    for sdf, expect in ((bumpy, want), (lambda p: np.linalg.norm(p[..., [0, 2]], axis=-1) - R, 0.0)):
        vol = volume_from_sdf(sdf, [R + a + 2, 2.0, R + a + 2], spacing_mm=0.1)
        b = hull_boundary(*contour_points(vol), vol.sweep_axis)
        got = hull_excess_mm(b.radii_mm, area_radii(vol.prob, vol.spacing_mm, vol.sweep_axis))
        np.testing.assert_allclose(got, expect, atol=0.03)
