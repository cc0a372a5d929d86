"""Chunked grid sampling equals direct evaluation; volumes keep spacing/origin/direction."""

from __future__ import annotations

import jax
import numpy as np
import pytest

from inrjax.grid import Grid
from inrjax.inr.siren import ModelConfig, make_field
from inrjax.io.volumes import read_volume, write_volume
from inrjax.sampling.grid import evaluate_points, sample_field


def test_chunked_sampling_matches_direct():
    init, apply = make_field(ModelConfig(num_freqs=2, depth=2, width=16, num_classes=3))
    params = init(jax.random.PRNGKey(0))
    grid = Grid(origin_mm=(-10.0, 5.0, 2.0), spacing_mm=(2.0, 1.5, 3.0), shape=(7, 5, 6))
    center, half = np.array([0.0, 8.0, 10.0]), np.array([20.0, 10.0, 15.0])
    intensity, probs = sample_field(apply, params, center, half, grid, chunk=37)  # 210 voxels, ragged chunks
    ijk = np.stack(np.meshgrid(*[np.arange(s) for s in grid.shape], indexing="ij"), -1).reshape(-1, 3)
    world = np.asarray(grid.origin_mm) + ijk * np.asarray(grid.spacing_mm)
    ip, logits = apply(params, ((world - center) / half).astype(np.float32))
    np.testing.assert_allclose(intensity.reshape(-1), ip, atol=1e-5)
    np.testing.assert_allclose(probs.reshape(-1, 3), jax.nn.softmax(logits), atol=1e-5)
    np.testing.assert_allclose(probs.sum(-1), 1.0, atol=1e-5)


def _half_space(params, x_unit):
    """An analytic 'field': intensity = the unit x coordinate, class 1 (almost surely) where
    ``x_unit < params``; the logit step is 1e4 per unit, a wall far sharper than any voxel."""
    x = x_unit[:, 0]
    logit = 1e4 * (params - x)
    return x, jax.numpy.stack([-logit, logit], -1) / 2


@pytest.mark.parametrize("s", [2, 3])
def test_supersampling_averages_each_voxel_over_its_sub_lattice(s):
    """With ``supersample = s`` a voxel's class probability is the fraction of its s^3 evenly
    spread points inside the wall (counted here by hand), and a linear intensity averages to its
    value at the voxel centre; ``s = 1`` is the centre itself."""
    grid = Grid(origin_mm=(-4.0, 0.0, 0.0), spacing_mm=(1.0, 2.0, 1.0), shape=(9, 2, 3))
    center, half = np.zeros(3), np.full(3, 10.0)
    wall = 0.113  # unit coordinates: world x = 1.13 mm, inside voxel i = 5 (centre 1.0 mm)
    x_mm = grid.origin_mm[0] + np.arange(grid.shape[0]) * grid.spacing_mm[0]
    sub = ((np.arange(s) + 0.5) / s - 0.5) * grid.spacing_mm[0]
    want = np.array([np.mean(x + sub < wall * half[0]) for x in x_mm])  # fraction of sub-points inside
    assert 0 < want[5] < 1 and want[4] == 1 and want[6] == 0
    intensity, probs = sample_field(_half_space, jax.numpy.float32(wall), center, half, grid, chunk=16,
                                    supersample=s)
    np.testing.assert_allclose(probs[..., 1], np.broadcast_to(want[:, None, None], grid.shape), atol=1e-6)
    np.testing.assert_allclose(intensity, np.broadcast_to((x_mm / half[0])[:, None, None], grid.shape), atol=1e-6)
    _, centre = sample_field(_half_space, jax.numpy.float32(wall), center, half, grid, chunk=16)
    np.testing.assert_array_equal(centre[..., 1], (x_mm < wall * half[0]).astype(np.float32)[:, None, None]
                                  * np.ones(grid.shape))


def test_supersample_must_be_a_positive_integer():
    from inrjax.sampling.fields import SamplingConfig

    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="sampling.supersample"):
            SamplingConfig(supersample=bad)

def test_point_evaluation_in_padded_chunks_matches_direct():
    init, apply = make_field(ModelConfig(num_freqs=2, depth=2, width=16, num_classes=3))
    params = init(jax.random.PRNGKey(0))
    pts = np.random.default_rng(0).uniform(-1, 1, (100, 3)).astype(np.float32)
    ip, logits = evaluate_points(apply, params, pts, chunk=37)  # 37 + 37 + 26 (padded)
    want_ip, want_logits = apply(params, pts)
    assert ip.shape == (100,) and logits.shape == (100, 3)
    np.testing.assert_allclose(ip, want_ip, atol=1e-5)
    np.testing.assert_allclose(logits, want_logits, atol=1e-5)


@pytest.mark.parametrize("ext", [".nii.gz", ".mha"])
def test_volume_geometry_round_trip(tmp_path, ext):
    vol = np.zeros((6, 5, 4), np.float32)
    vol[4, 1, 2] = 1.0  # a marker voxel
    origin, spacing = (-30.5, 12.0, -80.25), (0.5, 0.75, 1.25)
    path = write_volume(tmp_path / f"v{ext}", vol, origin, spacing)
    arr, o, s, d = read_volume(path)
    np.testing.assert_array_equal(arr, vol)
    np.testing.assert_allclose(o, origin, atol=1e-4)
    np.testing.assert_allclose(s, spacing, atol=1e-6)
    np.testing.assert_allclose(d, np.eye(3), atol=1e-6)
    import SimpleITK as sitk

    img = sitk.ReadImage(str(path))
    # The marker's physical point is origin + index * spacing (world mm), as 3D Slicer places it.
    np.testing.assert_allclose(img.TransformIndexToPhysicalPoint((4, 1, 2)),
                               np.asarray(origin) + np.array([4, 1, 2]) * spacing, atol=1e-4)


def test_coverage_of_tube_sweep_is_the_swept_fan():
    from inrjax.data import calibration
    from inrjax.data.synthetic import default_geometry, tube_sweep
    from inrjax.inr.data import bounding_box_mm
    from inrjax.sampling.coverage import coverage_mask

    sweep, _ = tube_sweep(num_frames=20, length_mm=40.0, geometry=default_geometry(32, 32))
    fan = calibration.fan_mask(sweep.geometry)
    grid = Grid.covering(*bounding_box_mm(sweep.W_T_I, fan), 1.5)
    cov = coverage_mask(sweep.W_T_I, fan, grid)
    centres = grid.voxel_centres(np.arange(grid.num_voxels)).reshape(grid.shape + (3,))
    # Truth: inside the fan of the probe placed at the voxel's y (sway is small), 1 mm inside the ends.
    tip_x = sweep.trajectory[:, 0]
    x = centres[..., 0] - np.interp(centres[..., 1], sweep.trajectory[:, 1], tip_x)
    depth = -centres[..., 2]
    g = sweep.geometry
    rho, phi = np.hypot(x, depth + g.radius_mm), np.arctan2(x, depth + g.radius_mm)
    inner = ((rho > g.radius_mm + 3) & (rho < g.radius_mm + g.depth_mm - 3) & (np.abs(phi) < g.opening_angle_rad / 2 - 0.05)
             & (centres[..., 1] > 3) & (centres[..., 1] < 37))
    outer = (rho > g.radius_mm + g.depth_mm + 4) | (np.abs(phi) > g.opening_angle_rad / 2 + 0.1) | (centres[..., 1] < -4)
    assert cov[inner].mean() > 0.99
    assert cov[outer].mean() < 0.01
