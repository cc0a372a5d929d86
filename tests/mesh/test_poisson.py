"""The paper's meshing chain (hull, FPS, normals, screened Poisson) on analytic volumes."""

import numpy as np
import trimesh

from inrjax.mesh import label_points, reconstruct_paper, reconstruct_points
from inrjax.mesh.boundary import contour_points

KW = dict(k=2000, depth=7)  # small enough for the shared CPU


def mean_abs_distance(mesh, sdf, n=20000):
    pts, _ = trimesh.sample.sample_surface(mesh.to_trimesh(), n, seed=0)
    return float(np.abs(sdf(pts)).mean())


def test_sphere_paper_path(sphere_case):
    R, sdf, vol = sphere_case
    mesh, info = reconstruct_paper(vol, **KW)
    assert mean_abs_distance(mesh, sdf) < 0.3
    assert info["watertight"] and info["n_fps_points"] == 2000
    np.testing.assert_allclose(info["volume_mm3"], 4 / 3 * np.pi * R**3, rtol=0.03)


def test_tube_paper_path(tube_case):
    (R, L), sdf, vol = tube_case
    mesh, info = reconstruct_paper(vol, **KW)
    assert mean_abs_distance(mesh, sdf) < 0.3
    assert info["watertight"]
    np.testing.assert_allclose(info["volume_mm3"], np.pi * R**2 * L + 4 / 3 * np.pi * R**3, rtol=0.03)


def test_tube_point_cloud_path(tube_case):
    # The literal label point cloud (voxel centres), slices across y, given as points + ids.
    (R, L), sdf, vol = tube_case
    pts, ids = label_points(vol)
    np.testing.assert_allclose(pts[:, 1], vol.origin_mm[1] + ids * vol.spacing_mm[1])
    mesh, info = reconstruct_points(pts, ids, sweep_axis=1, **KW)
    # Voxel-centre hulls sit inside the boundary by a fraction of the 0.5 mm voxel.
    assert mean_abs_distance(mesh, sdf) < 0.3
    assert info["watertight"]


def test_open_tube_is_cut_at_the_first_and_last_slice():
    """A vessel that runs through the whole imaged slab (a sweep that starts and stops on it):
    the surface ends at the first and last slice with flat caps, not Poisson's round caps that
    reach past them."""
    from tests.mesh.conftest import volume_from_sdf

    R = 7.0
    vol = volume_from_sdf(lambda p: np.linalg.norm(p[..., [0, 2]], axis=-1) - R, [R + 3, 15.0, R + 3])
    ys = vol.origin_mm[1] + np.arange(vol.prob.shape[1]) * vol.spacing_mm[1]
    mesh, info = reconstruct_paper(vol, **KW)
    lo, hi = np.asarray(mesh.vertices)[:, 1].min(), np.asarray(mesh.vertices)[:, 1].max()
    np.testing.assert_allclose([lo, hi], [ys[0], ys[-1]], atol=1e-6)
    assert info["watertight"]
    np.testing.assert_allclose(info["volume_mm3"], np.pi * R**2 * (ys[-1] - ys[0]), rtol=0.03)
    unclipped, _ = reconstruct_points(*contour_points(vol), sweep_axis=1, clip_to_slices=False, **KW)
    assert np.asarray(unclipped.vertices)[:, 1].max() > ys[-1] + 1.0  # what the cut removes


def test_fps_spacing_sets_one_point_per_area():
    """``spacing_mm``: the FPS count is the open tube's lateral area over spacing^2, and the
    mesh's edges follow the point spacing (a coarser spacing, longer edges)."""
    from inrjax.mesh.boundary import hull_boundary
    from inrjax.mesh.poisson import fps_count_for_spacing
    from inrjax.metrics.roughness import mean_edge_length
    from tests.mesh.conftest import volume_from_sdf

    R = 7.0
    vol = volume_from_sdf(lambda p: np.linalg.norm(p[..., [0, 2]], axis=-1) - R, [R + 3, 15.0, R + 3])
    pts, ids = contour_points(vol)
    b = hull_boundary(pts, ids, 1, 0.5)
    n_slices = len(np.unique(ids))
    lateral = 2 * np.pi * R * n_slices * vol.spacing_mm[1]  # each slice stands for one pitch
    np.testing.assert_allclose(fps_count_for_spacing(b, 1.5), lateral / 1.5**2, rtol=0.03)
    fine, info_f = reconstruct_points(pts, ids, 1, spacing_mm=1.0, depth=7)
    coarse, info_c = reconstruct_points(pts, ids, 1, spacing_mm=2.0, depth=7)
    np.testing.assert_allclose(info_f["n_fps_points"] / info_c["n_fps_points"], 4.0, rtol=0.02)
    assert mean_edge_length(coarse) > 1.3 * mean_edge_length(fine)
