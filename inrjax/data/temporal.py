"""Temporal calibration: the images' time against the tracker's, applied and estimated.

A tracker and a video source stamp their samples on clocks that differ by a latency of tens of
milliseconds. With offset ``dt``, the image stamped ``t_i`` was taken when the tracker read
``t_i + dt`` (PLUS's ``LocalTimeOffsetSec`` of the video source). :func:`shift_images` gives each frame
the probe pose at that time, SLERP between the rotations and linear between the translations of the
two tracker samples around it (scipy's :class:`~scipy.spatial.transform.Slerp`).

:func:`estimate_time_offset` finds ``dt`` from the images alone, by the consistency of overlapping
frames: the sweep is cut into alternating time blocks; for each candidate offset the frames of one set
of blocks are compounded and resliced at the other set's poses, and the offset with the least
disagreement wins. Where the probe passes the same tissue at different velocities (back and forth,
sideways), a wrong offset misplaces the passes differently and the disagreement grows; a sweep at one
constant velocity shifts every frame alike, the offset is then unobservable and the curve flat.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from inrjax.baselines.compounding.reslice import compound_intensity, reslice
from inrjax.types import Sweep, SweepError


def poses_at(times_s: np.ndarray, sample_times_s: np.ndarray, W_T_P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Probe poses ``[K, 4, 4]`` at ``times_s [K]`` from tracker samples ``(sample_times_s [M], W_T_P [M, 4, 4])``,
    and ``[K]`` bool: inside the sampled span (outside, the nearest sample's pose is returned)."""
    inside = (times_s >= sample_times_s[0]) & (times_s <= sample_times_s[-1])
    t = np.clip(times_s, sample_times_s[0], sample_times_s[-1])
    rot = Slerp(sample_times_s, Rotation.from_matrix(W_T_P[:, :3, :3]))(t)
    out = np.tile(np.eye(4), (len(t), 1, 1))
    out[:, :3, :3] = rot.as_matrix()
    out[:, :3, 3] = np.stack([np.interp(t, sample_times_s, W_T_P[:, k, 3]) for k in range(3)], -1)
    return out, inside


def shift_images(sweep: Sweep, offset_s: float) -> Sweep:
    """``sweep`` with frame ``i`` posed at ``t_i + offset_s`` (interpolated between its valid frames' poses);
    frames outside the valid frames' time span become invalid."""
    if not np.isfinite(offset_s):
        raise SweepError(f"time offset {offset_s!r} s is not finite")
    if offset_s == 0:
        return sweep
    samples = np.flatnonzero(sweep.valid)
    if len(samples) < 2:
        raise SweepError("a time offset needs at least two valid (tracked) frames to interpolate between")
    W_T_P, inside = poses_at(sweep.timestamps + offset_s, sweep.timestamps[samples], sweep.W_T_P[samples])
    valid = sweep.valid & inside
    if not valid.any():
        raise SweepError(f"time offset {offset_s} s moves every frame outside the tracked span")
    meta = {**sweep.metadata, "time_offset_s": float(offset_s) + float(sweep.metadata.get("time_offset_s", 0.0))}
    return sweep.replace(W_T_I=W_T_P @ sweep.P_T_I, valid=valid, metadata=meta)


def block_sets(timestamps: np.ndarray, block_s: float) -> np.ndarray:
    """``[N]`` bool: frames in even time blocks of ``block_s`` (the rest are the odd blocks)."""
    return (np.floor((timestamps - timestamps[0]) / block_s).astype(np.int64) % 2) == 0


def disagreement(sweep: Sweep, mask: np.ndarray, first: np.ndarray, spacing_mm: float, stride: int) -> float:
    """Mean squared difference between the frames of ``~first`` and the volume compounded from ``first``
    resliced at their poses, and the other way round (``mask [H, W]``: the pixels that carry data)."""
    errs, counts = 0.0, 0
    for a, b in ((first, ~first), (~first, first)):
        a, b = a & sweep.valid, b & sweep.valid
        if not a.any() or not b.any():
            continue
        vol = compound_intensity(sweep, a, mask, spacing_mm)
        sub = np.zeros_like(mask)
        sub[::stride, ::stride] = mask[::stride, ::stride]
        values, covered = reslice(vol, sweep.W_T_I[b], sub)
        diff = (values - sweep.frames[b][:, sub])[covered]
        errs += float((diff**2).sum())
        counts += int(covered.sum())
    return errs / counts if counts else np.nan


def estimate_time_offset(sweep: Sweep, mask: np.ndarray, *, max_offset_s: float = 0.2, step_s: float = 0.01,
                         block_s: float = 1.0, spacing_mm: float = 1.0, stride: int = 2) -> dict[str, float]:
    """The offset (s) of ``sweep``'s images against its poses that makes its overlapping frames agree best.

    Candidates every ``step_s`` within ``+-max_offset_s``; the best one is refined by the parabola through
    it and its neighbours. Returns ``time_offset_s`` (the estimate), ``time_offset_contrast`` (the
    disagreement's range over the candidates relative to its minimum: near 0 where the offset is not
    observable) and ``time_offset_at_edge`` (1.0 if the minimum is the range's end: widen it).
    """
    cands = np.arange(-max_offset_s, max_offset_s + step_s / 2, step_s)
    first = block_sets(sweep.timestamps, block_s)
    curve = np.array([disagreement(shift_images(sweep, float(d)), mask, first, spacing_mm, stride) for d in cands])
    if not np.isfinite(curve).any():
        raise SweepError("time offset: no two time blocks of the sweep overlap (nothing to compare)")
    k = int(np.nanargmin(curve))
    best = float(cands[k])
    if 0 < k < len(cands) - 1 and np.isfinite(curve[k - 1 : k + 2]).all():
        y0, y1, y2 = curve[k - 1 : k + 2]
        denom = y0 - 2 * y1 + y2
        if denom > 0:
            best += float(0.5 * step_s * (y0 - y2) / denom)
    lo = float(np.nanmin(curve))
    return {"time_offset_s": best, "time_offset_contrast": float((np.nanmax(curve) - lo) / max(lo, 1e-12)),
            "time_offset_at_edge": float(k in (0, len(cands) - 1))}
