"""JAX compounding against the numpy float path (the trusted reference) and PLUS's volumes."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from inrjax.baselines import compounding as C
from inrjax.baselines.compounding import paste_jax as J
from inrjax.baselines.compounding import splat_jax
from inrjax.grid import Grid

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "plus"
needs_data = pytest.mark.skipif(
    not (DATA / "SpinePhantomFreehand.igs.mha").exists(), reason=f"PLUS reference data not found at {DATA}"
)


def _rotation(rng, max_rad):
    a = rng.uniform(-max_rad, max_rad, 3)
    cx, cy, cz = np.cos(a)
    sx, sy, sz = np.sin(a)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _sweep(n=6, h=14, w=18, px_mm=0.3, seed=0):
    """Float frames ``[n, h, w]`` in [0, 1] on tilted planes stepping 0.4 mm along z."""
    rng = np.random.default_rng(seed)
    frames = rng.uniform(0.0, 1.0, (n, h, w)).astype(np.float32)
    T = np.zeros((n, 4, 4))
    for i in range(n):
        R = _rotation(rng, 0.3)
        T[i, :3, :3] = R @ np.diag([px_mm, px_mm, 1.0])
        T[i, :3, 3] = (rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), 0.4 * i)
        T[i, 3, 3] = 1.0
    return frames, T


def _assert_same(res_j, res_n, exact_acc=True):
    assert res_j.grid == res_n.grid
    assert res_j.volume.dtype == res_n.volume.dtype
    # float32 sums on the device vs float64 in numpy
    np.testing.assert_allclose(res_j.volume, res_n.volume, rtol=1e-5, atol=1e-6)
    if exact_acc:
        np.testing.assert_array_equal(res_j.accumulation, res_n.accumulation)
    else:  # float weights: rint(sum * 256) of float32 vs float64 sums may differ by one unit
        assert np.abs(res_j.accumulation.astype(int) - res_n.accumulation.astype(int)).max() <= 1


@pytest.mark.parametrize(
    "mode,interp,fixed",
    [(m, i, True) for m in ("MEAN", "MAXIMUM", "LATEST") for i in ("NEAREST_NEIGHBOR", "LINEAR")]
    + [("MEAN", "LINEAR", False), ("LATEST", "LINEAR", False), ("MAXIMUM", "NEAREST_NEIGHBOR", False)],
)
def test_matches_numpy_float_path_on_random_sweep(mode, interp, fixed):
    frames, T = _sweep()
    valid = np.array([True, True, False, True, True, True])
    opts = C.CompoundingOptions(
        output_spacing=(0.5, 0.5, 0.5), interpolation=interp, compounding=mode, fixed_point=fixed,
        clip_rectangle_origin=(2, 1), clip_rectangle_size=(13, 11),
    )
    want = C.compound(frames, T, valid, opts)
    got = J.compound_jax(frames, T, valid, opts, frames_per_chunk=4)  # 6 frames: one padded chunk
    # MEAN with float weights sums float32 on the device; every other case is exact
    _assert_same(got, want, exact_acc=fixed or mode != "MEAN" or interp == "NEAREST_NEIGHBOR")
    assert (got.accumulation > 0).sum() > 50  # the sweep really overlaps the grid


def test_fan_mask_threshold_skip_and_uint8_max():
    frames, T = _sweep(n=5, h=30, w=40, px_mm=0.2, seed=1)
    frames8 = np.rint(frames * 255).astype(np.uint8)
    opts = C.CompoundingOptions(
        output_spacing=(0.4, 0.4, 0.4), interpolation="LINEAR", compounding="MAXIMUM",
        fan_angles_deg=(-35.0, 35.0), fan_origin_px=(20.0, -5.0), fan_radius_start_px=8.0,
        fan_radius_stop_px=33.0, pixel_rejection_threshold=40.0, skip_interval=2,
    )
    got = J.compound_jax(frames8, T, None, opts)
    want = C.compound(frames8, T, None, opts)
    assert got.volume.dtype == np.uint8
    np.testing.assert_array_equal(got.volume, want.volume)  # MAXIMUM on uint8 is PLUS-exact
    np.testing.assert_array_equal(got.accumulation, want.accumulation)
    mean = dataclasses.replace(opts, compounding="MEAN", interpolation="NEAREST_NEIGHBOR")
    _assert_same(J.compound_jax(frames * 255, T, None, mean), C.compound(frames * 255, T, None, mean))


def test_chunk_size_does_not_change_the_result():
    frames, T = _sweep()  # the LATEST-LINEAR case above (its chunk-4 program is reused)
    opts = C.CompoundingOptions(
        output_spacing=(0.5, 0.5, 0.5), interpolation="LINEAR", compounding="LATEST",
        clip_rectangle_origin=(2, 1), clip_rectangle_size=(13, 11),
    )
    ref = J.compound_jax(frames, T, None, opts, frames_per_chunk=1)
    res = J.compound_jax(frames, T, None, opts, frames_per_chunk=4)  # one full chunk, one padded
    np.testing.assert_array_equal(res.volume, ref.volume)
    np.testing.assert_array_equal(res.accumulation, ref.accumulation)


def test_latest_takes_the_last_frame_even_if_smaller():
    frames = np.stack([np.full((2, 2), 0.9, np.float32), np.full((2, 2), 0.2, np.float32)])
    T = np.stack([np.diag([0.5, 0.5, 1.0, 1.0])] * 2)
    grid = Grid((0.0, 0.0, 0.0), (0.5, 0.5, 0.5), (2, 2, 1))
    for mode, want in (("LATEST", 0.2), ("MAXIMUM", 0.9), ("MEAN", 0.55)):
        opts = C.CompoundingOptions(output_spacing=(0.5,) * 3, compounding=mode)
        res = J.compound_jax(frames, T, None, opts, grid, frames_per_chunk=2)  # both frames in one step
        np.testing.assert_allclose(res.volume, want, rtol=1e-6)
        np.testing.assert_array_equal(res.accumulation, 512 if mode == "MEAN" else 256)


def test_splat_compiles_once_for_repeated_calls():
    frames, T = _sweep(n=4, seed=3)
    opts = C.CompoundingOptions(output_spacing=(0.5,) * 3, interpolation="LINEAR")
    grid = C.auto_grid(T, np.ones(4, bool), frames.shape[1:], opts)
    J.compound_jax(frames, T, None, opts, grid, frames_per_chunk=2)
    J.compound_jax(frames[::-1].copy(), T[::-1].copy(), None, opts, grid, frames_per_chunk=2)
    spec = splat_jax.SplatSpec(grid.shape, frames.shape[1:], "LINEAR", "MEAN", True, 2)
    assert splat_jax.make_splat_cached(spec)._cache_size() == 1


# ----------------------------------------------------------------------------- PLUS data


@pytest.fixture(scope="module")
def spine():
    from inrjax.data import plus

    seq = plus.read_sequence(DATA / "SpinePhantomFreehand.igs.mha")
    out = {}
    for name in ("NN_MEAN", "LN_MAXI"):
        cfg = plus.read_plus_config(DATA / f"Config_VolumeReconstruction_SpinePhantom_{name}.xml")
        W_T_I, ok = plus.transform_chain(seq, "Image", "Reference", cfg)
        out[name] = (W_T_I, ok, C.CompoundingOptions.from_plus(cfg.volume_reconstruction, cfg.hole_filling))
    return seq.frames, out


def _reference(name: str) -> np.ndarray:
    import SimpleITK as sitk

    return sitk.GetArrayFromImage(sitk.ReadImage(str(DATA / f"VolumeReconstructorTest{name}volumeRef.mha")))


@needs_data
def test_plus_linear_maximum_is_bit_exact_to_plus_reference(spine):
    frames, cfgs = spine
    W_T_I, ok, opts = cfgs["LN_MAXI"]
    res = J.compound_jax(frames, W_T_I, ok, opts)  # 820 x 616 uint8 frames
    want = _reference("LNMAXI")
    assert res.grid.zyx_shape == want.shape and res.volume.dtype == np.uint8
    np.testing.assert_array_equal(res.volume, want)  # PLUS's own criterion is |err| <= 2


@needs_data
def test_plus_nn_mean_float_frames_match_numpy(spine):
    frames, cfgs = spine
    W_T_I, ok, opts = cfgs["NN_MEAN"]
    opts = dataclasses.replace(opts, fill_holes=False)
    f = frames.astype(np.float32) / 255.0
    _assert_same(J.compound_jax(f, W_T_I, ok, opts), C.compound(f, W_T_I, ok, opts))


@needs_data
@pytest.mark.parametrize("mode", ["MEAN", "LATEST"])
def test_plus_linear_float_frames_match_numpy(spine, mode):
    frames, cfgs = spine
    W_T_I, ok, opts = cfgs["LN_MAXI"]
    opts = dataclasses.replace(opts, compounding=mode)
    f = frames[6:8].astype(np.float32) / 255.0  # 2 frames keep the numpy reference quick
    _assert_same(J.compound_jax(f, W_T_I[6:8], ok[6:8], opts), C.compound(f, W_T_I[6:8], ok[6:8], opts))


@needs_data
def test_plus_nn_mean_uint8_is_rounded_exact_mean_not_plus_running_mean(spine):
    """uint8 MEAN in JAX is round(exact mean); PLUS truncates a running integer mean, which only
    ever loses. Measured on this sequence (hit voxels, no hole filling): 52 % equal to PLUS,
    69 % within 2 grey levels, at most 17 above; so PLUS's <= 2 criterion is NOT met for MEAN
    (the numpy module's integer path meets it). The accumulation buffer is identical."""
    frames, cfgs = spine
    W_T_I, ok, opts = cfgs["NN_MEAN"]
    opts = dataclasses.replace(opts, fill_holes=False)
    got = J.compound_jax(frames, W_T_I, ok, opts)
    want = C.compound(frames, W_T_I, ok, opts)  # PLUS-exact integer path
    np.testing.assert_array_equal(got.accumulation, want.accumulation)
    hit = want.accumulation > 0
    d = got.volume.astype(int)[hit] - want.volume.astype(int)[hit]
    assert d.min() >= 0 and d.max() <= 17
    assert 0.5 <= (d == 0).mean() and 0.65 <= (d <= 2).mean() < 0.995
