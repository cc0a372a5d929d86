"""Cohort padding keeps every real frame and masks the rest."""

from __future__ import annotations

import numpy as np
import pytest

from inrjax.data.cohort import make_cohort
from inrjax.data.synthetic import default_geometry, tube_sweep
from inrjax.types import SweepError


def test_padding_and_mask():
    a, _ = tube_sweep(num_frames=5, geometry=default_geometry(16, 16))
    b, _ = tube_sweep(num_frames=8, geometry=default_geometry(16, 16))
    c = make_cohort([a, b], volunteer_ids=[7, 9])
    assert c.frames.shape == (2, 8, 16, 16) and c.size == 2
    assert c.frame_mask.sum(1).tolist() == [5, 8]
    np.testing.assert_array_equal(c.frames[0, :5], a.frames)
    assert not c.frames[0, 5:].any() and np.allclose(c.W_T_I[0, 5:], np.eye(4))
    assert c.volunteer_ids.tolist() == [7, 9]


def test_shape_mismatch_names_volunteer():
    a, _ = tube_sweep(num_frames=5, geometry=default_geometry(16, 16))
    b, _ = tube_sweep(num_frames=5, geometry=default_geometry(20, 16))
    with pytest.raises(SweepError, match="volunteer 1 has image shape"):
        make_cohort([a, b])
    with pytest.raises(SweepError, match="no sweeps"):
        make_cohort([])
