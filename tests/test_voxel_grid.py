"""The one voxel grid: world-axis tuples, the two array layouts and the world <-> index maps."""

from __future__ import annotations

import numpy as np
import pytest

from inrjax.grid import Grid

GRID = Grid(origin_mm=(-10.0, 5.0, 2.0), spacing_mm=(2.0, 1.5, 3.0), shape=(7, 5, 6))


def test_covering_grid_spans_box():
    g = Grid.covering([0, 0, 0], [10.2, 5.0, 3.0], 1.0)
    lo = np.asarray(g.origin_mm)
    hi = lo + (np.asarray(g.shape) - 1) * np.asarray(g.spacing_mm)
    assert (lo <= [0, 0, 0]).all() and (hi >= [10.2, 5.0, 3.0]).all()
    with pytest.raises(ValueError, match="exceeds"):
        Grid.covering([0, 0, 0], [1000, 1, 1], 0.1)


def test_zyx_volume_is_the_xyz_volume_with_its_axes_reversed():
    xyz = np.random.default_rng(0).random(GRID.shape)
    zyx = np.ascontiguousarray(xyz.transpose(2, 1, 0))  # as PLUS / SimpleITK store it
    assert zyx.shape == GRID.zyx_shape == (6, 5, 7)
    np.testing.assert_array_equal(GRID.xyz_from_zyx(zyx), xyz)
    with pytest.raises(ValueError, match=r"\[nz, ny, nx\]"):
        GRID.xyz_from_zyx(xyz)


def test_voxel_centres_and_index_map_agree():
    flat = np.arange(GRID.num_voxels)
    world = GRID.voxel_centres(flat)  # C order of an [nx, ny, nz] array
    ijk = np.stack(np.unravel_index(flat, GRID.shape), -1)
    np.testing.assert_allclose(world, np.asarray(GRID.origin_mm) + ijk * np.asarray(GRID.spacing_mm))
    back = np.c_[world, np.ones(len(world))] @ GRID.index_T_world().T
    np.testing.assert_allclose(back[:, :3], ijk, atol=1e-12)
