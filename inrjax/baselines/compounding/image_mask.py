"""Which pixels of a frame PLUS pastes: the clip rectangle and the fan mask (image pixels)."""

from __future__ import annotations

import math

import numpy as np

from inrjax.baselines.compounding.fixed_point import plus_floor
from inrjax.baselines.compounding.options import CompoundingOptions


def _clip_bounds(image_shape: tuple[int, int], opts: CompoundingOptions) -> tuple[int, int, int, int]:
    """PLUS ``GetClipExtent`` with image origin 0 and spacing 1: ``(x0, x1, y0, y1)`` inclusive."""
    h, w = image_shape
    (cx, cy), (sw, sh) = opts.clip_rectangle_origin, opts.clip_rectangle_size
    if sw <= 0 or sh <= 0:  # PLUS then uses origin = extent min, size = extent max
        cx, cy, sw, sh = 0, 0, w - 1, h - 1
    x0, x1 = sorted((math.ceil(cx), math.floor(cx + sw)))
    y0, y1 = sorted((math.ceil(cy), math.floor(cy + sh)))
    x0, x1, y0, y1 = max(x0, 0), min(x1, w - 1), max(y0, 0), min(y1, h - 1)
    if x0 > x1:
        x0, x1 = 0, -1
    if y0 > y1:
        y0, y1 = 0, -1
    return x0, x1, y0, y1


def pixel_mask(image_shape: tuple[int, int], opts: CompoundingOptions) -> np.ndarray:
    """``[H, W]`` bool: pixels PLUS pastes, from the clip rectangle and the fan mask.

    Per row (PLUS ``vtkOptimizedInsertSlice``): fan lines ``x = tan(angle) * (y - y0) + x0``
    (1 pixel inside), the stop radius and (skipping the middle) the start radius, all in
    pixels around ``fan_origin_px``, intersected with the clip rectangle.
    """
    h, w = image_shape
    x0c, x1c, y0c, y1c = _clip_bounds(image_shape, opts)
    ys = np.arange(h)
    start = np.zeros(h, np.int64)
    end = np.full(h, w - 1, np.int64)
    skip = np.zeros(h, bool)
    s0 = np.zeros(h, np.int64)
    s1 = np.full(h, -1, np.int64)
    tl, tr = (math.tan(math.radians(a)) for a in opts.fan_angles_deg)
    if tl > tr:
        tl, tr = tr, tl
    if tl != 0 or tr != 0:
        fx, fy = opts.fan_origin_px
        y = ys - fy
        start = np.maximum(start, -plus_floor(-(tl * y + fx + 1)))
        end = np.minimum(end, plus_floor(tr * y + fx - 1))
        d2 = y * y
        stop = opts.fan_radius_stop_px**2 - d2
        outside = stop < 0
        dx = np.sqrt(np.maximum(stop, 0.0))
        start = np.where(outside, 0, np.maximum(start, -plus_floor(-(fx - dx + 1))))
        end = np.where(outside, -1, np.minimum(end, plus_floor(fx + dx - 1)))
        st = opts.fan_radius_start_px**2 - d2
        skip = (st > 0) & ~outside
        ds = np.sqrt(np.maximum(st, 0.0))
        s0 = np.where(skip, -plus_floor(-(fx - ds + 1)), s0)
        s1 = np.where(skip, plus_floor(fx + ds - 1), s1)
    start = np.maximum(start, x0c)
    end = np.minimum(end, x1c)
    empty = (start > end) | (ys < y0c) | (ys > y1c)
    start = np.where(empty, 0, start)
    end = np.where(empty, -1, end)
    # PLUS: a skipped middle that overlaps one side only just shortens the segment.
    left = skip & (s0 < start)
    start = np.where(left & (start < s1 + 1), s1 + 1, start)
    end = np.where(left & (end < start), start - 1, end)
    right = skip & ~left & (s1 > end)
    end = np.where(right & (end > s0 - 1), s0 - 1, end)
    end = np.where(right & (end < start), start - 1, end)
    skip = skip & ~left & ~right
    x = np.arange(w)[None, :]
    mask = (x >= start[:, None]) & (x <= end[:, None])
    mask &= ~(skip[:, None] & (x >= s0[:, None]) & (x <= s1[:, None]))
    return mask
