"""Seed agreement: Dice of each seed's label with the seeds' mean, against counted voxels."""

import numpy as np
import pytest

from inrjax.metrics.agreement import MIN_AGREEMENT_DICE, seed_agreement_dice


def test_a_seed_that_loses_a_tenth_of_the_vessel_is_the_one_flagged():
    tube = np.zeros((20, 50, 20), np.float32)
    tube[5:15, :, 5:15] = 1.0  # a square vessel along y, 50 slices
    broken = tube.copy()
    broken[:, 20:25] = 0.0  # collapsed in 5 of its 50 slices
    dice = seed_agreement_dice([tube, tube, broken])
    # Two seeds of three keep the vessel, so the mean is the whole tube: Dice 2 * 0.9 / 1.9.
    np.testing.assert_allclose(dice, [1.0, 1.0, 2 * 0.9 / 1.9])
    assert list(np.flatnonzero(dice < MIN_AGREEMENT_DICE)) == [2]


def test_agreement_needs_two_seeds_and_survives_empty_fields():
    with pytest.raises(ValueError, match="at least 2 seeds"):
        seed_agreement_dice([np.zeros((2, 2, 2))])
    np.testing.assert_array_equal(seed_agreement_dice([np.zeros((2, 2, 2))] * 2), [1.0, 1.0])
