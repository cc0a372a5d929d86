"""Frames are intensities in [0, 1]: uint8 grey levels are scaled on load, float frames outside
[0, 1] are refused naming the frame, other dtypes are refused."""

from __future__ import annotations

import numpy as np
import pytest

from inrjax.data.sweeps import load_sweep, save_sweep
from inrjax.types import SweepError


def test_uint8_frames_are_scaled_to_unit_range_on_load(tiny_sweep, tmp_path):
    grey = np.rint(tiny_sweep.frames * 255).astype(np.uint8)
    grey[0, 0, 0], grey[1, 0, 0] = 0, 255
    sweep = tiny_sweep.replace(frames=grey, metadata={})
    assert sweep.frames.dtype == np.float32 and sweep.metadata["intensity_scale"] == 255.0
    np.testing.assert_array_equal(sweep.frames, grey.astype(np.float32) / np.float32(255))
    assert sweep.frames[0, 0, 0] == 0.0 and sweep.frames[1, 0, 0] == 1.0
    np.testing.assert_array_equal(np.rint(sweep.frames * 255).astype(np.uint8), grey)  # exact inverse
    sweep.validate()
    # A user's npz with uint8 frames: written as uint8, loaded scaled.
    raw = dict(np.load(save_sweep(tiny_sweep, tmp_path / "s.npz")))
    raw["frames"] = grey
    np.savez(tmp_path / "u8.npz", **raw)
    loaded = load_sweep(tmp_path / "u8.npz")
    np.testing.assert_array_equal(loaded.frames, sweep.frames)


@pytest.mark.parametrize("value", [1.0 + 2 ** -20, -1e-7, 255.0])
def test_float_frames_outside_the_unit_range_are_refused_naming_the_frame(tiny_sweep, value):
    frames = tiny_sweep.frames.copy()
    frames[3, 5, 7] = value
    with pytest.raises(SweepError, match=r"frames: frame 3 has intensities in .* outside \[0, 1\]"):
        tiny_sweep.replace(frames=frames).validate()


def test_integer_frames_other_than_uint8_are_refused(tiny_sweep):
    with pytest.raises(SweepError, match="dtype uint16 is not float intensities"):
        tiny_sweep.replace(frames=(tiny_sweep.frames * 1000).astype(np.uint16)).validate()
