"""ASSD, HD95 and Dice against analytic values for concentric and shifted spheres."""

import numpy as np
import pytest
import trimesh

from inrjax.metrics import accuracy, dice, point_to_mesh_distance, surface_distances, voxelize
from inrjax.types import Mesh


def sphere(R, c=(0.0, 0.0, 0.0), sub=4):
    tm = trimesh.creation.icosphere(subdivisions=sub, radius=R)
    return Mesh(tm.vertices + np.asarray(c), tm.faces)


def test_point_to_mesh_distance_exact():
    m = sphere(10.0)
    p = np.array([[0, 0, 15.0], [3, 4, 0], [0, 0, 0.5]])
    d = point_to_mesh_distance(p, m)
    # Facets sag inside the sphere by at most l^2 / (8R) ~ 0.01 mm at this resolution.
    np.testing.assert_allclose(d, [5.0, 5.0, 9.5], atol=0.02)


def test_concentric_spheres_distances():
    a, b = sphere(10.0), sphere(11.0)
    r = surface_distances(a, b, n_samples=5000)
    np.testing.assert_allclose([r["assd_mm"], r["hd95_mm"]], [1.0, 1.0], atol=0.03)
    same = surface_distances(a, a, n_samples=5000)
    assert same["assd_mm"] < 1e-3 and same["hd95_mm"] < 1e-3  # 1 um: exact up to candidate misses


def test_hd95_sees_a_local_bump_assd_barely():
    a = sphere(10.0)
    v = a.vertices.copy()
    top = v[:, 2] > 9.0  # a cap of area 2 pi R h = 20 pi mm^2, 10% of the sphere
    v[top] *= 1.3
    r = surface_distances(a, Mesh(v, a.faces), n_samples=5000)
    assert r["hd95_mm"] > 1.0 and r["assd_mm"] < 0.5 * r["hd95_mm"]


def test_voxelize_volume_and_dice_analytic():
    R1, R2 = 10.0, 8.0
    a, b = sphere(R1), sphere(R2)
    r = dice(a, b, spacing_mm=0.4)
    np.testing.assert_allclose(r["dice"], 2 * R2**3 / (R1**3 + R2**3), atol=0.01)
    np.testing.assert_allclose(r["volume_a_mm3"], 4 / 3 * np.pi * R1**3, rtol=0.02)
    # Two unit-radius-scaled spheres shifted by d: lens volume pi (4R + d)(2R - d)^2 / 12.
    R, d = 8.0, 6.0
    lens = np.pi * (4 * R + d) * (2 * R - d) ** 2 / 12
    r = dice(sphere(R), sphere(R, (d, 0, 0)), spacing_mm=0.4)
    np.testing.assert_allclose(r["dice"], lens / (4 / 3 * np.pi * R**3), atol=0.01)


def test_voxelize_box_exact():
    box = Mesh.from_trimesh(trimesh.creation.box(extents=[4.0, 6.0, 2.0]))
    occ = voxelize(box, origin_mm=np.array([-4.75, -4.75, -4.75]), spacing_mm=0.5, shape=(20, 20, 20))
    assert occ.sum() == 8 * 12 * 4  # voxel centres strictly inside a grid-aligned box


def test_accuracy_dict():
    out = accuracy(sphere(10.0), sphere(10.0), n_samples=2000, dice_spacing_mm=0.5)
    assert out["dice"] == pytest.approx(1.0) and out["assd_mm"] < 1e-3
