"""PLUS-like compounding: PLUS's own regression volumes, plus hand-computed cases."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from inrjax.baselines import compounding as C
from inrjax.data import plus
from inrjax.grid import Grid

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "plus"
needs_data = pytest.mark.skipif(
    not (DATA / "SpinePhantomFreehand.igs.mha").exists(), reason=f"PLUS reference data not found at {DATA}"
)


def _reference(name: str):
    import SimpleITK as sitk

    img = sitk.ReadImage(str(DATA / f"VolumeReconstructorTest{name}volumeRef.mha"))
    return sitk.GetArrayFromImage(img), img


@needs_data
@pytest.mark.parametrize("config,ref", [("NN_MEAN", "NNMEAN"), ("LN_MAXI", "LNMAXI")])
def test_matches_plus_reference_volume(config, ref):
    seq = plus.read_sequence(DATA / "SpinePhantomFreehand.igs.mha")
    cfg = plus.read_plus_config(DATA / f"Config_VolumeReconstruction_SpinePhantom_{config}.xml")
    W_T_I, ok = plus.transform_chain(seq, "Image", "Reference", cfg)
    opts = C.CompoundingOptions.from_plus(cfg.volume_reconstruction, cfg.hole_filling)
    res = C.compound(seq.frames, W_T_I, ok, opts)
    want, img = _reference(ref)
    assert res.grid.shape == img.GetSize()
    np.testing.assert_allclose(res.grid.origin_mm, img.GetOrigin(), atol=1e-3)  # file keeps 6 significant digits
    np.testing.assert_allclose(res.grid.spacing_mm, img.GetSpacing())
    assert res.volume.dtype == np.uint8
    err = np.abs(res.volume.astype(int) - want.astype(int))
    # Measured: NN_MEAN 100 % within 2 (max 1, 99.6 % exact); LN_MAXI bit-exact.
    assert (err <= 2).mean() >= 0.995
    assert err.max() <= 2  # PLUS's own regression criterion
    assert (res.volume > 0).sum() == pytest.approx((want > 0).sum(), rel=1e-3)


def _frame_at(values: np.ndarray, spacing=0.5, offset=(0.0, 0.0, 0.0)):
    T = np.diag([spacing, spacing, 1.0, 1.0])
    T[:3, 3] = offset
    return T


def _grid(n=(6, 5, 3), spacing=0.5):
    return Grid(origin_mm=(0.0, 0.0, 0.0), spacing_mm=(spacing,) * 3, shape=n)


def test_frame_at_known_pose_lands_in_predicted_voxels():
    frame = np.arange(1, 13, dtype=np.uint8).reshape(3, 4)  # H=3, W=4
    T = _frame_at(frame, offset=(0.5, 0.0, 1.0))  # pixel (x, y) -> (0.5 + x/2, y/2, 1.0) mm
    res = C.compound(frame[None], T[None], options=C.CompoundingOptions(output_spacing=(0.5,) * 3), grid=_grid())
    want = np.zeros((3, 5, 6), np.uint8)
    want[2, 0:3, 1:5] = frame  # z index 2 (1.0 mm), x shifted by one voxel
    np.testing.assert_array_equal(res.volume, want)
    np.testing.assert_array_equal(res.accumulation > 0, want > 0)
    # rotated 90 deg about z: pixel x runs along +y, pixel y along -x
    R = np.array([[0, -0.5, 0, 2.0], [0.5, 0, 0, 0.0], [0, 0, 1, 0.0], [0, 0, 0, 1.0]])
    res = C.compound(frame[None], R[None], grid=_grid())
    for y in range(3):
        for x in range(4):
            assert res.volume[0, x, 4 - y] == frame[y, x]


@pytest.mark.parametrize(
    "mode,want,acc", [("MEAN", (10 + 21) // 2, 512), ("MAXIMUM", 21, 256), ("LATEST", 21, 256)]
)
def test_two_overlapping_frames(mode, want, acc):
    frames = np.stack([np.full((2, 2), 10, np.uint8), np.full((2, 2), 21, np.uint8)])
    T = np.stack([_frame_at(None)] * 2)
    opts = C.CompoundingOptions(output_spacing=(0.5,) * 3, compounding=mode)
    res = C.compound(frames, T, options=opts, grid=_grid((2, 2, 1)))
    np.testing.assert_array_equal(res.volume, want)
    np.testing.assert_array_equal(res.accumulation, acc)


def test_mean_of_three_is_plus_truncating_running_mean():
    # PLUS: 10 -> (21*256 + 10*256)//512 = 15 -> (40*256 + 15*512)//768 = 23 (true mean 23.67)
    frames = np.stack([np.full((1, 1), v, np.uint8) for v in (10, 21, 40)])
    T = np.stack([_frame_at(None)] * 3)
    res = C.compound(frames, T, options=C.CompoundingOptions(compounding="MEAN"), grid=_grid((1, 1, 1)))
    assert int(res.volume[0, 0, 0]) == 23
    assert int(res.accumulation[0, 0, 0]) == 3 * 256
    res_f = C.compound(frames.astype(np.float32) / 255, T, options=C.CompoundingOptions(), grid=_grid((1, 1, 1)))
    assert float(res_f.volume[0, 0, 0]) * 255 == pytest.approx(71 / 3, rel=1e-6)  # float frames: exact mean


def test_frames_in_one_voxel_and_invalid_frames_skipped():
    frames = np.stack([np.array([[10, 30]], np.uint8), np.array([[200, 200]], np.uint8)])
    T = np.stack([_frame_at(None, spacing=0.2)] * 2)  # both pixels of a frame hit voxel 0
    opts = C.CompoundingOptions(compounding="MEAN")
    res = C.compound(frames, T, valid=np.array([True, False]), options=opts, grid=_grid((1, 1, 1)))
    assert int(res.volume[0, 0, 0]) == 20 and int(res.accumulation[0, 0, 0]) == 512


def test_linear_max_splats_only_corners_with_weight_at_least_one_eighth():
    frame = np.full((1, 1), 99, np.uint8)
    T = np.eye(4)
    T[:3, 3] = (1.25, 1.25, 1.25)  # voxel index (1.25, 1.25, 1.25) at spacing 1
    opts = C.CompoundingOptions(output_spacing=(1.0,) * 3, interpolation="LINEAR", compounding="MAXIMUM")
    res = C.compound(frame[None], T[None], options=opts, grid=Grid((0, 0, 0), (1, 1, 1), (3, 3, 3)))
    # weights: 0.75^3 = 0.42 at (1,1,1); 0.75^2 * 0.25 = 0.14 at its 3 face neighbours toward +; rest < 1/8
    hit = {tuple(int(v) for v in z) for z in np.argwhere(res.volume == 99)}
    assert hit == {(1, 1, 1), (2, 1, 1), (1, 2, 1), (1, 1, 2)}
    assert int(res.accumulation[1, 1, 1]) == round(0.421875 * 256)


def test_linear_mean_weighted_average_float_frames():
    # pixel values 0.2 and 0.6 at x = 0.25 and 0.75 between voxel centres 0 and 1
    frame = np.array([[0.2, 0.6]], np.float32)
    T = np.diag([0.5, 1.0, 1.0, 1.0])
    T[0, 3] = 0.25
    opts = C.CompoundingOptions(output_spacing=(1.0,) * 3, interpolation="LINEAR", compounding="MEAN")
    res = C.compound(frame[None], T[None], options=opts, grid=Grid((0, 0, 0), (1, 1, 1), (2, 1, 1)))
    np.testing.assert_allclose(res.volume[0, 0], [(0.75 * 0.2 + 0.25 * 0.6), (0.25 * 0.2 + 0.75 * 0.6)], atol=1e-3)


def test_fan_mask_rows_match_hand_computation():
    opts = C.CompoundingOptions(fan_angles_deg=(-30.0, 30.0), fan_origin_px=(50.0, 0.0), fan_radius_stop_px=50.0,
                                fan_radius_start_px=10.0)
    m = C.pixel_mask((60, 101), opts)
    # row 40: lines at 50 -/+ 40 tan 30 = 26.9 / 73.1 (one pixel inside) -> 28..72
    assert np.flatnonzero(m[40]).tolist() == list(range(28, 73))
    assert not m[55].any()  # beyond the stop radius
    # row 5: the start radius sqrt(100 - 25) = 8.66 covers the whole 49..51 span -> empty
    assert not m[5].any()
    wide = C.CompoundingOptions(fan_angles_deg=(-60.0, 60.0), fan_origin_px=(50.0, 0.0), fan_radius_stop_px=50.0,
                                fan_radius_start_px=10.0)
    # row 8: lines 50 -/+ 8 tan 60 -> 38..62; start radius 6 skips 45..55
    assert np.flatnonzero(C.pixel_mask((60, 101), wide)[8]).tolist() == list(range(38, 45)) + list(range(56, 63))


def test_clip_rectangle_limits_pasted_pixels():
    frame = np.full((4, 4), 7, np.uint8)
    opts = C.CompoundingOptions(output_spacing=(1.0,) * 3, clip_rectangle_origin=(1, 1), clip_rectangle_size=(2, 1))
    m = C.pixel_mask((4, 4), opts)
    assert np.argwhere(m).tolist() == [[1, 1], [1, 2], [1, 3], [2, 1], [2, 2], [2, 3]]  # PLUS: x1 = 1 + 2
    res = C.compound(frame[None], np.eye(4)[None], options=opts, grid=Grid((0, 0, 0), (1, 1, 1), (4, 4, 1)))
    assert int((res.volume > 0).sum()) == 6


def test_auto_grid_spans_valid_frames():
    T0, T1 = np.eye(4), np.eye(4)
    T1[2, 3] = 3.0
    g = C.auto_grid(np.stack([T0, T1]), np.array([True, True]), (11, 21), C.CompoundingOptions(output_spacing=(0.5,) * 3))
    assert g.origin_mm == (0.0, 0.0, 0.0) and g.shape == (41, 21, 7)
    g = C.auto_grid(np.stack([T0, T1]), np.array([True, False]), (11, 21), C.CompoundingOptions())
    assert g.shape == (21, 11, 1)


def test_stick_hole_filling_hand_computed():
    vol = np.zeros((1, 1, 8), np.uint8)
    vol[0, 0, 2], vol[0, 0, 5] = 10, 40
    acc = (vol > 0).astype(np.uint16) * 256
    out = C.fill_holes(vol, acc, [C.HoleFillingElement("STICK", stick_length_limit=9, num_sticks=1)])
    # PLUS: weightFwd = (rvs + 1) / (fwd + rvs + 1): x=3 -> 0.5*10 + 0.5*40; x=4 -> 0.25*10 + 0.75*40 = 32.5 -> 32
    assert out[0, 0].tolist() == [0, 0, 10, 25, 32, 40, 0, 0]
    short = C.fill_holes(vol, acc, [C.HoleFillingElement("STICK", stick_length_limit=3)])
    assert short[0, 0, 3] == 0  # stick 2->5 is 4 voxels, longer than the limit


def test_gaussian_hole_filling_and_ratio():
    vol = np.full((3, 3, 3), 50, np.uint8)
    vol[1, 1, 1] = 0
    acc = (vol > 0).astype(np.uint16) * 256
    out = C.fill_holes(vol, acc, [C.HoleFillingElement("GAUSSIAN", size=3, stdev=1.0, min_ratio=0.5)])
    assert out[1, 1, 1] == 50
    out = C.fill_holes(vol, acc, [C.HoleFillingElement("GAUSSIAN", size=3, stdev=1.0, min_ratio=0.99)])
    assert out[1, 1, 1] == 0  # 26/27 known < 0.99


def test_label_masks_compound_to_label_volume():
    labels = np.zeros((2, 2, 2), np.int32)
    labels[0, 0, 0] = 1
    labels[1, 0, 0] = 1
    labels[1, 1, 1] = 1  # only one of the two frames says class 1 here
    T = np.stack([np.eye(4)] * 2)
    grid = Grid((0, 0, 0), (1, 1, 1), (2, 2, 1))
    lab, _ = C.compound_labels(labels, T, options=C.CompoundingOptions(compounding="MEAN"), grid=grid)
    assert lab[0].tolist() == [[1, 0], [0, 0]]  # MEAN 127 < background 128 at (1, 1)
    lab, _ = C.compound_labels(labels, T, options=C.CompoundingOptions(compounding="MAXIMUM"), grid=grid)
    assert lab[0].tolist() == [[1, 0], [0, 1]]


def test_options_from_plus_attributes():
    o = C.CompoundingOptions.from_plus(
        {"OutputSpacing": "0.5 0.5 0.5", "ClipRectangleOrigin": "0 0", "ClipRectangleSize": "820 616",
         "Interpolation": "LINEAR", "CompoundingMode": "MAXIMUM", "FillHoles": "ON", "Optimization": "FULL"},
        [{"Type": "STICK", "StickLengthLimit": "9", "NumberOfSticksToUse": "1"}],
    )
    assert o.interpolation == "LINEAR" and o.compounding == "MAXIMUM" and o.fill_holes
    assert o.hole_filling[0].stick_length_limit == 9 and o.fixed_point
    assert C.CompoundingOptions.from_plus({"OutputSpacing": "1 1 1", "Compounding": "OFF"}).compounding == "LATEST"
    with pytest.raises(ValueError, match="OutputSpacing"):
        C.CompoundingOptions.from_plus({})


def test_hole_filling_sized_in_mm_fills_the_same_gap_at_any_spacing():
    # Two known slabs 3 mm apart (a gap between exhale clusters): a kernel 2 mm either side
    # bridges it at 1 mm and at 0.5 mm spacing; the same kernel in voxels (size 5) at 0.5 mm
    # spacing reaches only 1 mm and leaves the gap's middle empty.
    assert C.HoleFillingElement.gaussian_mm(1.0) == C.HoleFillingElement("GAUSSIAN", size=5, stdev=1.0, min_ratio=0.1)
    for sp in (1.0, 0.5):
        n = int(round(9.0 / sp))
        z = (np.arange(n) + 0.5) * sp  # voxel centres, mm
        vol = np.zeros((n, 5, 5), np.uint8)
        vol[(z < 3.0) | (z > 6.0)] = 200
        acc = (vol > 0).astype(np.uint16) * 256
        mid = int(4.5 / sp)
        assert C.fill_holes(vol, acc, [C.HoleFillingElement.gaussian_mm(sp)])[mid, 2, 2] == 200
    voxels = C.fill_holes(vol, acc, [C.HoleFillingElement("GAUSSIAN", size=5, stdev=1.0, min_ratio=0.1)])
    assert voxels[mid, 2, 2] == 0
