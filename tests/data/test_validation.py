"""Each kind of bad sweep gets its own error naming the field and the frame."""

from __future__ import annotations

import numpy as np
import pytest

from inrjax.data import pose_chain
from inrjax.types import SweepError


def test_good_sweep_passes(tiny_sweep):
    assert tiny_sweep.validate() is tiny_sweep


@pytest.mark.parametrize("field,index", [("W_T_I", (3, 0, 3)), ("frames", (5, 2, 2))])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_nan_and_inf_name_frame(tiny_sweep, field, index, bad):
    arr = getattr(tiny_sweep, field).copy()
    arr[index] = bad
    with pytest.raises(SweepError, match=rf"{field}.*frame {index[0]}.*NaN or inf"):
        tiny_sweep.replace(**{field: arr}).validate()


def test_non_orthonormal_rotation(tiny_sweep):
    W = tiny_sweep.W_T_I.copy()
    W[7] = W[7] @ np.diag([1.0, 1.0, 1.0, 1.0])
    W[7, :3, :3] = (pose_chain.rotation_about([0, 0, 1], 0.1) * 1.05) @ tiny_sweep.W_T_P[7, :3, :3]
    W[7] = W[7] @ tiny_sweep.P_T_I
    with pytest.raises(SweepError, match="frame 7 rotation is not orthonormal"):
        tiny_sweep.replace(W_T_I=W).validate()


def test_reflection_det_minus_one(tiny_sweep):
    W_T_P = tiny_sweep.W_T_P.copy()
    W_T_P[4, :3, 0] *= -1.0  # still orthonormal, det = -1
    with pytest.raises(SweepError, match="frame 4 rotation has det = -1"):
        tiny_sweep.replace(W_T_I=W_T_P @ tiny_sweep.P_T_I).validate()


def test_bottom_row(tiny_sweep):
    W = tiny_sweep.W_T_I.copy()
    W[2, 3] = [0.0, 0.0, 0.1, 1.0]
    with pytest.raises(SweepError, match="frame 2 bottom row"):
        tiny_sweep.replace(W_T_I=W).validate()


def test_frames_labels_shape_mismatch(tiny_sweep):
    with pytest.raises(SweepError, match="labels: shape .* differs from frames"):
        tiny_sweep.replace(labels=tiny_sweep.labels[:, :-1]).validate()


def test_labels_out_of_range(tiny_sweep):
    labels = tiny_sweep.labels.copy()
    labels[9, 0, 0] = 2  # num_classes = 2
    with pytest.raises(SweepError, match=r"labels: frame 9 has values outside \[0, 1\]"):
        tiny_sweep.replace(labels=labels).validate()
    labels[9, 0, 0] = -1
    with pytest.raises(SweepError, match="labels: frame 9"):
        tiny_sweep.replace(labels=labels).validate()


def test_timestamps_not_increasing(tiny_sweep):
    t = tiny_sweep.timestamps.copy()
    t[6] = t[5]
    with pytest.raises(SweepError, match="timestamps: frame 6 .* is not after frame 5"):
        tiny_sweep.replace(timestamps=t).validate()


def test_zero_frames(tiny_sweep):
    with pytest.raises(SweepError, match="zero frames"):
        tiny_sweep.select(np.zeros(tiny_sweep.num_frames, bool)).validate()


def test_all_empty_labels(tiny_sweep):
    empty = tiny_sweep.replace(labels=np.zeros_like(tiny_sweep.labels))
    with pytest.raises(SweepError, match="all background"):
        empty.validate()
    empty.validate(require_labels=False)  # fine when labels are not required


def test_geometry_mismatch(tiny_sweep):
    with pytest.raises(SweepError, match="differs from geometry"):
        tiny_sweep.replace(frames=tiny_sweep.frames[:, :, :-1], labels=tiny_sweep.labels[:, :, :-1]).validate()


def test_optional_trajectory_shape(tiny_sweep):
    with pytest.raises(SweepError, match="trajectory: expected shape"):
        tiny_sweep.replace(trajectory=np.zeros((3, 3))).validate()
