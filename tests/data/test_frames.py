"""A folder of tracked frames (data=frames): the layouts, the pose conventions of the probe file, the
Ultra-NeRF synthetic sweep with its shipped probe file, and every bad input refused with its file named."""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from inrjax.data import synthetic
from inrjax.data.frames import read_frame_folder, read_probe_file
from inrjax.types import SweepError

ULTRANERF = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "ultranerf_synthetic_l2"
needs_ultranerf = pytest.mark.skipif(not (ULTRANERF / "poses.npy").exists(),
                                     reason=f"Ultra-NeRF synthetic data not found at {ULTRANERF}")

LINEAR = """probe: {kind: linear, width_mm: 40.0, depth_mm: 30.0}
poses: {maps: MAPS, units: UNITS, layout: LAYOUT, lateral_axis: x, depth_axis: y, origin_px: [10, 0]}
"""


def _rigid(rng, n):
    from scipy.spatial.transform import Rotation

    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = Rotation.from_rotvec(rng.normal(0, 0.3, (n, 3))).as_matrix()
    T[:, :3, 3] = rng.normal(0, 50, (n, 3))
    return T


def _folder(tmp_path, n=5, h=15, w=20, maps="probe_to_world", units="mm", layout="row_major", poses_as="npy"):
    rng = np.random.default_rng(3)
    frames = rng.integers(0, 256, (n, h, w)).astype(np.uint8)
    (tmp_path / "images").mkdir()
    for i, f in enumerate(frames):
        iio.imwrite(tmp_path / "images" / f"{i}.png", f)
    W_T_U = _rigid(rng, n)
    stored = W_T_U.copy()
    if units == "m":
        stored[:, :3, 3] /= 1000.0
    if maps == "world_to_probe":
        stored = np.linalg.inv(stored)
    if layout == "column_major":
        stored = stored.transpose(0, 2, 1)
    if poses_as == "npy":
        np.save(tmp_path / "poses.npy", stored)
    else:
        np.savetxt(tmp_path / f"poses.{poses_as}", stored.reshape(n, 16), delimiter="," if poses_as == "csv" else " ")
    (tmp_path / "probe.yaml").write_text(LINEAR.replace("MAPS", maps).replace("UNITS", units).replace("LAYOUT", layout))
    return frames, W_T_U


@pytest.mark.parametrize("maps,units,layout,poses_as", [
    ("probe_to_world", "mm", "row_major", "npy"), ("world_to_probe", "m", "column_major", "txt"),
    ("probe_to_world", "m", "row_major", "csv")])
def test_pixels_land_where_the_convention_says(tmp_path, maps, units, layout, poses_as):
    frames, W_T_U = _folder(tmp_path, maps=maps, units=units, layout=layout, poses_as=poses_as)
    s = read_frame_folder(tmp_path)
    np.testing.assert_array_equal(np.rint(s.frames * 255).astype(np.uint8), frames)
    # pixel (u, v) lies at origin + (u - 10) * 2 mm along the pose's x and v * 2 mm along its y (40 / 20, 30 / 15)
    u, v = 17, 9
    want = W_T_U[:, :3, 3] + (u - 10) * 2.0 * W_T_U[:, :3, 0] + v * 2.0 * W_T_U[:, :3, 1]
    got = (s.W_T_I @ np.array([u, v, 0.0, 1.0]))[:, :3]
    np.testing.assert_allclose(got, want, atol=1e-9)
    assert np.allclose(np.linalg.det(s.W_T_P[:, :3, :3]), 1.0)
    assert s.metadata["timestamps"] == "10 Hz assumed" and s.timestamps[1] == pytest.approx(0.1)


def test_stacks_masks_and_timestamps(tmp_path):
    import nibabel

    frames, _ = _folder(tmp_path)
    masks = np.zeros(frames.shape, np.uint8)
    masks[:, 4:9, 6:12] = 1
    nibabel.save(nibabel.Nifti1Image(masks.transpose(2, 1, 0), np.eye(4)), tmp_path / "masks.nii.gz")
    np.savetxt(tmp_path / "timestamps.txt", 3.0 + 0.05 * np.arange(len(frames)))
    s = read_frame_folder(tmp_path)
    np.testing.assert_array_equal(s.labels, masks.astype(np.int32))
    np.testing.assert_allclose(s.timestamps, 3.0 + 0.05 * np.arange(len(frames)))
    np.savetxt(tmp_path / "poses.txt", np.zeros((5, 16)))
    with pytest.raises(SweepError, match="both poses.npy and poses.txt; keep one"):
        read_frame_folder(tmp_path)


def test_bad_inputs_are_refused_naming_the_file(tmp_path):
    frames, W_T_U = _folder(tmp_path)
    np.save(tmp_path / "poses.npy", W_T_U[:4])
    with pytest.raises(SweepError, match=r"poses\.npy: 4 poses for the 5 frames"):
        read_frame_folder(tmp_path)
    bad = W_T_U.copy()
    bad[2, :3, :3] *= 1.1
    np.save(tmp_path / "poses.npy", bad)
    with pytest.raises(SweepError, match=r"poses\.npy: pose 2 is not rigid"):
        read_frame_folder(tmp_path)
    nan = W_T_U.copy()
    nan[3, 0, 3] = np.nan
    np.save(tmp_path / "poses.npy", nan)
    with pytest.raises(SweepError, match=r"poses\.npy: pose 3 is not finite"):
        read_frame_folder(tmp_path)
    np.save(tmp_path / "poses.npy", W_T_U)
    np.save(tmp_path / "masks.npy", np.zeros((5, 15, 19), np.uint8))
    with pytest.raises(SweepError, match=r"masks\.npy: masks of shape \[5, 15, 19\]"):
        read_frame_folder(tmp_path)
    (tmp_path / "masks.npy").unlink()
    (tmp_path / "probe.yaml").write_text("probe: {kind: linear, width_mm: 40.0}\nposes: {}\n")
    with pytest.raises(SweepError, match=r"probe\.yaml: probe\.depth_mm is missing"):
        read_frame_folder(tmp_path)
    (tmp_path / "probe.yaml").write_text(LINEAR.replace("MAPS", "probe_to_world").replace("UNITS", "cm")
                                         .replace("LAYOUT", "row_major"))
    with pytest.raises(SweepError, match=r"probe\.yaml: poses\.units is 'cm'"):
        read_frame_folder(tmp_path)
    (tmp_path / "probe.yaml").write_text("probe: [1\n")
    with pytest.raises(SweepError, match=r"probe\.yaml: not valid YAML"):
        read_frame_folder(tmp_path)
    (tmp_path / "images" / "2.png").write_bytes(b"\x89PNG garbage")
    with pytest.raises(SweepError, match="images"):
        read_frame_folder(tmp_path, probe="ultranerf_synthetic")
    with pytest.raises(SweepError, match="no such probe file"):
        read_probe_file(tmp_path / "nope.yaml")


def test_convex_probe_maps_pixels_as_the_paper_geometry(tmp_path):
    geom = synthetic.default_geometry(32, 24)
    from inrjax.data import calibration

    n = 3
    frames = np.zeros((n, 24, 32), np.float32)
    np.save(tmp_path / "frames.npy", frames)
    W_T_P = _rigid(np.random.default_rng(1), n)
    # the file's pose frame: lateral along its -y, depth along its x (inrjax's P: x lateral, z depth)
    U_T_P = np.eye(4)
    U_T_P[:3, :3] = np.stack([[0, -1, 0], np.cross([1, 0, 0], [0, -1, 0]), [1, 0, 0]], 1)
    np.save(tmp_path / "poses.npy", W_T_P @ np.linalg.inv(U_T_P))
    (tmp_path / "probe.yaml").write_text(
        "probe: {kind: convex, radius_mm: 40.0, opening_angle_deg: 60.0, depth_mm: 70.0}\n"
        "poses: {maps: probe_to_world, units: mm, layout: row_major, lateral_axis: -y, depth_axis: x}\n")
    s = read_frame_folder(tmp_path)
    np.testing.assert_allclose(s.W_T_I, W_T_P @ calibration.probe_T_image(geom), atol=1e-9)


@needs_ultranerf
def test_ultranerf_l2_loads_with_its_documented_geometry():
    s = read_frame_folder(ULTRANERF, probe="ultranerf_synthetic")
    assert s.frames.shape == (200, 512, 256)
    poses = np.load(ULTRANERF / "poses.npy").astype(np.float64)
    # Ultra-NeRF's get_rays_us_linear: column i of the top row at t + R @ [(i - 128) * 80 / 256, 0, 0];
    # row j at depth j * 140 / 512 along R's y
    for i, j in ((128, 0), (0, 0), (255, 511)):
        want = poses[:, :3, 3] + np.einsum("nij,j->ni", poses[:, :3, :3], [(i - 128) * 80 / 256, j * 140 / 512, 0])
        got = (s.W_T_I @ np.array([i, j, 0.0, 1.0]))[:, :3]
        # the file's rotations are up to 0.01 off SO(3): projected, a pixel 140 mm deep moves by up to ~1 mm
        assert np.abs(got - want).max() < 1.5
    assert np.abs(s.W_T_I[:, :3, 3] - (poses[:, :3, 3] - 128 * 80 / 256 * s.W_T_P[:, :3, 0])).max() < 1e-4
