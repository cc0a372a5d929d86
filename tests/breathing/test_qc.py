"""Segmentation QC: planted bad slices are flagged, good ones are not."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from inrjax.breathing import qc

SPACING = (0.5, 0.4)  # mm per column, per row


def disk_labels(radii_mm, shape=(64, 64), centre_px=(32.0, 30.0)):
    """``[N, H, W]`` labels: one disk per slice of the given radius (mm), anisotropic pixels."""
    v, u = np.mgrid[: shape[0], : shape[1]]
    x = (u - centre_px[0]) * SPACING[0]
    z = (v - centre_px[1]) * SPACING[1]
    r = np.hypot(x, z)
    return np.stack([(r <= R).astype(np.int32) for R in radii_mm])


def test_radius_of_clean_disks_and_no_flags():
    radii = 8.0 + 1.5 * np.sin(np.linspace(0, np.pi, 30))  # a gentle bulge, < 25% per slice
    res = qc.segmentation_qc(disk_labels(radii), SPACING)
    assert not res.flagged.any()
    np.testing.assert_allclose(res.radius_mm, radii, atol=0.15)  # digitisation of the disk
    assert res.weight.dtype == np.float32 and (res.weight == 1).all()


def test_largest_component_removes_blobs_and_keeps_weight():
    lab = disk_labels([8.0] * 10)
    lab[4, 2:5, 2:5] = 1  # a spurious blob away from the aorta
    res = qc.segmentation_qc(lab, SPACING)
    assert res.labels[4, 2:5, 2:5].sum() == 0
    np.testing.assert_array_equal(res.labels[4], lab[3])
    assert not res.flagged.any()


@settings(max_examples=15, deadline=None)
@given(
    bad=st.lists(st.integers(0, 9).map(lambda k: 4 * k), min_size=1, max_size=4, unique=True),
    kind=st.sampled_from(["shrink", "leak", "empty"]),
)
def test_planted_bad_slices_are_flagged(bad, kind):
    # bad slices at least 4 apart: fewer than half of any slice's neighbours are bad, so the
    # centred median stays a good slice's radius (with bad = [0, 2, 3] slice 1's median is not)
    radii = np.full(40, 8.0) + 0.02 * np.arange(40)  # slow drift, well inside the tolerance
    lab = disk_labels(radii)
    for i in bad:
        if kind == "shrink":
            lab[i] = disk_labels([4.0])[0]  # under-segmented: half the radius
        elif kind == "leak":
            lab[i] = disk_labels([13.0])[0]  # leaked into the surroundings
        else:
            lab[i] = 0
    res = qc.segmentation_qc(lab, SPACING, max_rel_change=0.25, window=5)
    np.testing.assert_array_equal(np.flatnonzero(res.flagged), sorted(bad))
    assert (res.weight[sorted(bad)] == 0).all()


def test_fraction_is_configurable():
    radii = np.full(12, 8.0)
    radii[6] = 9.6  # +20%
    lab = disk_labels(radii)
    assert qc.segmentation_qc(lab, SPACING, max_rel_change=0.1).flagged[6]
    assert not qc.segmentation_qc(lab, SPACING, max_rel_change=0.3).flagged.any()


def test_slice_mask_excludes_unjudged_slices():
    lab = disk_labels([8.0] * 8)
    mask = np.ones(8, bool)
    mask[2] = False
    res = qc.segmentation_qc(lab, SPACING, slice_mask=mask)
    np.testing.assert_array_equal(res.flagged, ~mask)


def test_bad_input():
    with pytest.raises(qc.QCError, match="shape"):
        qc.segmentation_qc(np.zeros((4, 4), np.int32), SPACING)
    with pytest.raises(qc.QCError, match="no judged slice"):
        qc.segmentation_qc(np.zeros((3, 8, 8), np.int32), SPACING)
    with pytest.raises(qc.QCError, match="spacing"):
        qc.segmentation_qc(disk_labels([5.0]), (0.0, 1.0))
    with pytest.raises(qc.QCError, match="dtype"):
        qc.segmentation_qc(np.zeros((3, 8, 8)), SPACING)


def test_centred_reference_follows_aneurysm_growth_causal_cascades():
    # An aneurysm widening from 7 to 14 mm over 24 slices (3 %/slice; 16 % over 5 slices),
    # then clusters of exhale slices with jumps of 30 % between clusters, plus one planted leak.
    radii = np.r_[np.linspace(7.0, 9.0, 8), np.linspace(11.7, 14.0, 8), np.linspace(14.0, 12.0, 8)]
    radii[19] = 20.0  # a leak
    labels = disk_labels(radii, shape=(96, 96), centre_px=(48.0, 48.0))
    centred = qc.segmentation_qc(labels, SPACING)
    assert np.flatnonzero(centred.flagged).tolist() == [19]
    causal = qc.segmentation_qc(labels, SPACING, reference="causal")
    assert causal.flagged[8:].sum() > 8  # the paper's moving average never recovers after the jump
    with pytest.raises(qc.QCError, match="reference"):
        qc.segmentation_qc(labels, SPACING, reference="ahead")
