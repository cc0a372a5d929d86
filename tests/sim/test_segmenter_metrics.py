"""Dice, failed frames and false alarms on hand-made masks."""

import numpy as np
import pytest

from inrjax.data.masks import largest_component
from sim.segmenter import metrics as sm

H = W = 20


def box(y0, y1, x0, x1):
    m = np.zeros((H, W), bool)
    m[y0:y1, x0:x1] = True
    return m


def test_hand_worked_scores():
    truth = box(5, 9, 5, 9)  # 16 px
    masks = np.stack([
        truth,  # exact
        box(5, 9, 7, 11),  # half overlap: Dice 2 * 8 / 32 = 0.5
        np.zeros((H, W), bool),  # empty: failed
        box(5, 6, 5, 7) | box(12, 18, 12, 18),  # largest blob (36 px) misses: failed
        box(6, 8, 6, 8),  # 4 px: fewer than 8 = empty for the servo: failed, Dice 2 * 4 / 20
    ])
    labels = np.repeat(truth[None], 5, 0)
    s = sm.frame_scores(masks, labels, min_area_px=8)
    np.testing.assert_allclose(s["dice"], [1.0, 0.5, 0.0, 2 * 2 / (16 + 38), 0.4])
    np.testing.assert_array_equal(s["failed"], [False, False, True, True, True])
    summ = sm.summarize(s)
    assert summ["aorta_frames"] == 5 and summ["failed_rate"] == pytest.approx(0.6)
    assert summ["dice_mean"] == pytest.approx(np.mean([1.0, 0.5, 0.0, 4 / 54, 0.4]))
    inter, tot = 16 + 8 + 0 + 2 + 4, 32 + 32 + 16 + 54 + 20
    assert summ["dice_pooled"] == pytest.approx(2 * inter / tot)


def test_false_alarms_only_on_frames_without_aorta():
    empty = np.zeros((3, H, W), bool)
    masks = np.stack([box(0, 3, 0, 3), box(0, 2, 0, 2), np.zeros((H, W), bool)])  # 9 px, 4 px, none
    s = sm.summarize(sm.frame_scores(masks, empty, min_area_px=8))
    assert s["aorta_frames"] == 0 and np.isnan(s["dice_mean"]) and np.isnan(s["failed_rate"])
    assert s["false_alarm_rate"] == pytest.approx(1 / 3)


def test_largest_component_is_eight_connected():
    m = np.zeros((6, 6), bool)
    m[0, 0] = m[1, 1] = m[2, 2] = True  # a diagonal: one 8-connected component
    m[4:6, 4:6] = False
    m[5, 0] = m[5, 1] = True
    np.testing.assert_array_equal(largest_component(m), np.eye(6, dtype=bool) & (np.arange(6) < 3)[:, None])
    assert not largest_component(np.zeros((4, 4), bool)).any()
