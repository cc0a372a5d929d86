"""Umbrella-Laplacian roughness: the sphere's analytic value; noise raises it; volume change."""

import numpy as np
import pytest
import trimesh

from inrjax.metrics import mean_edge_length, mesh_volume, roughness, umbrella_laplacian
from inrjax.types import Mesh

R = 10.0


@pytest.fixture(scope="module")
def sphere():
    return Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=4, radius=R))


def test_radial_part_is_exact_on_sphere(sphere):
    # For |v_i| = |v_j| = R: (mean_j v_j - v_i) . (-v_i / R) = mean_j |v_j - v_i|^2 / (2R).
    L = umbrella_laplacian(sphere)
    v = sphere.vertices
    tm = sphere.to_trimesh()
    expect = np.array([np.mean(np.sum((v[nb] - v[i]) ** 2, 1)) for i, nb in enumerate(tm.vertex_neighbors)]) / (2 * R)
    np.testing.assert_allclose(np.einsum("ni,ni->n", L, -v / R), expect, rtol=1e-10)


def octahedron(R):
    v = np.concatenate([np.eye(3), -np.eye(3)]) * R
    f = [[0, 1, 2], [1, 3, 2], [3, 4, 2], [4, 0, 2], [1, 0, 5], [3, 1, 5], [4, 3, 5], [0, 4, 5]]
    return Mesh(v, np.array(f, np.int64))


@pytest.mark.parametrize("kind", ["icosahedron", "octahedron"])
def test_sphere_roughness_matches_analytic_value(kind):
    # Vertex-transitive sphere meshes with equal edges: |L| = l^2 / (2R) exactly at every vertex
    # (no tangential part), so mean = median = l^2 / (2R), and l / (2R) relative
    # (octahedron: l = sqrt(2) R, |L| = R).
    m = (Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=0, radius=R)) if kind == "icosahedron"
         else octahedron(R))
    r = roughness(m)
    le = mean_edge_length(m)
    np.testing.assert_allclose(r["laplacian_mean_mm"], le**2 / (2 * R), rtol=3e-3)
    np.testing.assert_allclose(r["laplacian_median_mm"], le**2 / (2 * R), rtol=3e-3)
    np.testing.assert_allclose(r["laplacian_mean_rel"], le / (2 * R), rtol=3e-3)


def test_fine_sphere_normal_part_analytic_and_resolution_scaling(sphere):
    # Finer icospheres are irregular: |L| gains a tangential part but its normal part stays l^2/(2R).
    L = umbrella_laplacian(sphere)
    le = mean_edge_length(sphere)
    normal = np.einsum("ni,ni->n", L, -sphere.vertices / R)
    np.testing.assert_allclose(normal.mean(), le**2 / (2 * R), rtol=0.01)
    r = roughness(sphere)
    assert r["laplacian_mean_mm"] >= normal.mean()
    # Halving the edge quarters the value in mm (and halves the relative one).
    fine = roughness(Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=5, radius=R)))
    np.testing.assert_allclose(fine["laplacian_mean_mm"] / r["laplacian_mean_mm"], 0.28, rtol=0.05)


def test_noise_raises_roughness(sphere):
    rng = np.random.default_rng(0)
    vals = []
    for sigma in [0.0, 0.02, 0.05, 0.2]:
        v = sphere.vertices * (1 + sigma / R * rng.standard_normal((len(sphere.vertices), 1)))
        vals.append(roughness(Mesh(v, sphere.faces))["laplacian_mean_mm"])
    assert np.all(np.diff(vals) > 0)
    # Noise-dominated: radial noise sigma gives |L| ~ E|N(0, sigma^2 (1 + 1/6))| = sqrt(2/pi) sigma sqrt(7/6).
    np.testing.assert_allclose(vals[-1], np.sqrt(2 / np.pi) * 0.2 * np.sqrt(7 / 6), rtol=0.1)


def test_volume_change_catches_shrinking(sphere):
    shrunk = Mesh(0.9 * sphere.vertices, sphere.faces)
    r = roughness(shrunk, reference=sphere)
    np.testing.assert_allclose(r["volume_change"], 0.9**3 - 1, rtol=1e-9)
    assert r["laplacian_mean_mm"] < roughness(sphere)["laplacian_mean_mm"]  # looks smoother
    np.testing.assert_allclose(mesh_volume(sphere), 4 / 3 * np.pi * R**3, rtol=0.01)


def test_bad_mesh():
    with pytest.raises(ValueError, match="faces"):
        umbrella_laplacian(Mesh(np.zeros((3, 3)), np.zeros((0, 3), np.int64)))


def test_end_margin_leaves_out_the_caps():
    """A capped cylinder along y: its cap rims are creases with large Laplacians; with the
    end margin only the wall counts."""
    import trimesh

    from inrjax.metrics.roughness import roughness
    from inrjax.types import Mesh

    tm = trimesh.creation.cylinder(radius=10.0, height=40.0, sections=64)
    tm.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))  # axis -> y
    tm = tm.subdivide_to_size(2.0)
    mesh = Mesh.from_trimesh(tm)
    every = roughness(mesh)
    wall = roughness(mesh, end_axis=1, end_margin_mm=2.0)
    assert wall["laplacian_mean_mm"] < every["laplacian_mean_mm"]
    assert roughness(mesh, end_axis=1, end_margin_mm=0.0) == every
