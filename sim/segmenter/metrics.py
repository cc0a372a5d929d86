"""Per-frame scores of a segmenter against the truth, and their summary (host side, numpy).

Definitions (``min_area_px`` is the servo's: a mask with fewer pixels shows no aorta):
  - aorta frame: the truth has at least ``min_area_px`` pixels;
  - Dice ``2 |M & T| / (|M| + |T|)`` per aorta frame, averaged over aorta frames (and
    pooled: the same ratio of sums over all of them);
  - failed frame (aorta frames only): the mask is empty (fewer than ``min_area_px``
    pixels) or its largest 8-connected component does not touch the true aorta, i.e.
    the servo would have no target or the wrong one;
  - false alarm (frames without aorta): the mask has at least ``min_area_px`` pixels.
"""

from __future__ import annotations

import numpy as np

from inrjax.data.masks import largest_component


def frame_scores(masks: np.ndarray, labels: np.ndarray, min_area_px: float = 8.0) -> dict[str, np.ndarray]:
    """Per-frame ``{"aorta", "dice", "failed", "false_alarm", "inter", "area", "truth_area"}``
    (``[N]`` each) of ``masks [N, H, W]`` against ``labels [N, H, W]`` (> 0 = aorta)."""
    m, t = np.asarray(masks) > 0, np.asarray(labels) > 0
    inter = (m & t).sum((1, 2))
    area, truth = m.sum((1, 2)), t.sum((1, 2))
    aorta = truth >= min_area_px
    # 1e-9: a frame with both empty counts Dice 0 here; only aorta frames are averaged.
    dice = 2.0 * inter / np.maximum(area + truth, 1e-9)
    hits = np.array([(largest_component(mi) & ti).any() for mi, ti in zip(m, t)])
    failed = aorta & ((area < min_area_px) | ~hits)
    false_alarm = (truth == 0) & (area >= min_area_px)
    return {"aorta": aorta, "dice": dice, "failed": failed, "false_alarm": false_alarm,
            "inter": inter, "area": area, "truth_area": truth}


def summarize(scores: dict[str, np.ndarray]) -> dict[str, float]:
    """``{frames, aorta_frames, dice_mean, dice_median, dice_pooled, failed_rate,
    false_alarm_rate}`` (rates over aorta / aorta-free frames; NaN where there are none)."""
    a = scores["aorta"]
    empty = scores["truth_area"] == 0
    nan = float("nan")
    pooled = 2.0 * scores["inter"][a].sum() / max(scores["area"][a].sum() + scores["truth_area"][a].sum(), 1)
    return {
        "frames": int(a.size), "aorta_frames": int(a.sum()), "empty_frames": int(empty.sum()),
        "dice_mean": float(scores["dice"][a].mean()) if a.any() else nan,
        "dice_median": float(np.median(scores["dice"][a])) if a.any() else nan,
        "dice_pooled": float(pooled) if a.any() else nan,
        "failed_rate": float(scores["failed"][a].mean()) if a.any() else nan,
        "false_alarm_rate": float(scores["false_alarm"][empty].mean()) if empty.any() else nan,
    }
