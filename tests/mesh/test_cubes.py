"""Marching cubes from analytic label volumes: surfaces within 0.3 mm of the truth, in world mm."""

import numpy as np
import pytest
import trimesh

from inrjax.mesh import LabelVolume, MeshingError, marching_cubes
from tests.mesh.conftest import sphere_sdf, volume_from_sdf


def mean_abs_distance(mesh, sdf, n=20000):
    pts, _ = trimesh.sample.sample_surface(mesh.to_trimesh(), n, seed=0)
    return float(np.abs(sdf(pts)).mean())


def test_sphere_within_tolerance_and_outward(sphere_case):
    R, sdf, vol = sphere_case
    mesh, info = marching_cubes(vol)
    d = mean_abs_distance(mesh, sdf)
    assert d < 0.3 and d < 0.05  # the bound, and what sub-voxel interpolation reaches
    assert info["watertight"] and info["n_components"] == 1
    np.testing.assert_allclose(info["volume_mm3"], 4 / 3 * np.pi * R**3, rtol=0.01)  # > 0: outward


def test_tube_within_tolerance(tube_case):
    (R, L), sdf, vol = tube_case
    mesh, info = marching_cubes(vol)
    assert mean_abs_distance(mesh, sdf) < 0.05
    np.testing.assert_allclose(info["volume_mm3"], np.pi * R**2 * L + 4 / 3 * np.pi * R**3, rtol=0.01)


def test_vertices_follow_origin(sphere_case):
    _, _, vol = sphere_case
    shift = np.array([10.0, -3.0, 250.0])
    a, _ = marching_cubes(vol)
    b, _ = marching_cubes(LabelVolume(vol.prob, vol.origin_mm + shift, vol.spacing_mm, vol.sweep_axis))
    np.testing.assert_allclose(b.vertices.mean(0) - a.vertices.mean(0), shift, atol=1e-9)
    np.testing.assert_allclose(a.vertices.mean(0), 0.0, atol=0.05)  # the sphere is at the world origin


def test_open_object_is_closed_by_padding():
    # A slab filling the grid up to its border: padding closes it into a box.
    prob = np.zeros((6, 6, 6))
    prob[:, :, :3] = 1.0
    mesh, info = marching_cubes(LabelVolume(prob, np.zeros(3), np.ones(3)))
    assert info["watertight"]
    with pytest.raises(MeshingError, match="never crosses"):
        marching_cubes(LabelVolume(np.zeros((4, 4, 4)), np.zeros(3), np.ones(3)))


def test_bad_volume_errors():
    with pytest.raises(MeshingError, match="shape"):
        LabelVolume(np.zeros((4, 4)), np.zeros(3), np.ones(3))
    with pytest.raises(MeshingError, match="spacing"):
        LabelVolume(np.zeros((4, 4, 4)), np.zeros(3), np.array([1.0, 0.0, 1.0]))
    with pytest.raises(MeshingError, match="sweep_axis"):
        LabelVolume(np.zeros((4, 4, 4)), np.zeros(3), np.ones(3), sweep_axis=3)


def test_split_surface_reports_the_kept_share():
    """Two separate spheres (radii 8 and 6 mm): the mesh keeps the larger, whose share of the
    faces is its share of the area, 64 / (64 + 36)."""
    def two(p):
        return np.minimum(sphere_sdf(p, 8.0, (0.0, -10.0, 0.0)), sphere_sdf(p, 6.0, (0.0, 9.0, 0.0)))

    mesh, info = marching_cubes(volume_from_sdf(two, [11.0, 20.0, 11.0]))
    assert info["n_components"] == 2
    assert info["kept_face_fraction"] == pytest.approx(0.64, abs=0.03)
    np.testing.assert_allclose(info["volume_mm3"], 4 / 3 * np.pi * 8.0**3, rtol=0.01)
    _, whole = marching_cubes(volume_from_sdf(lambda p: sphere_sdf(p, 8.0), [11.0] * 3))
    assert whole["kept_face_fraction"] == 1.0
