"""PLUS's MEAN compounding of integer frames: a running integer mean in processing order.

PLUS updates a voxel pixel by pixel (frame, row, column; LINEAR: corners 7 .. 0), so the
rounding of every step depends on what came before. :func:`run_sequential` replays that
order per voxel, vectorised over voxels; the steps are PLUS's nearest-neighbour and
trilinear (18.14 fixed point) updates. Accumulation in units of 1/256 pixel, saturating.
"""

from __future__ import annotations

import numpy as np

from inrjax.baselines.compounding.fixed_point import ACC_MAX, ACC_THRESHOLD, ACC_UNIT, FIXED_BITS, FIXED_HALF, FIXED_ONE


def run_sequential(idx, vals, wts, out, acc, step) -> None:
    """Apply ``step(out, acc, v, w) -> (out, acc)`` to each voxel's contributions in order.

    Vectorised over voxels: contributions are stably grouped by voxel, then the k-th
    contribution of every voxel is applied at once, k = 0, 1, ... (a loop over ranks,
    not pixels). ``out``/``acc`` are flat int64 views updated in place.
    """
    if idx.size == 0:
        return
    order = np.argsort(idx, kind="stable")
    s_idx = idx[order]
    starts = np.flatnonzero(np.r_[True, s_idx[1:] != s_idx[:-1]])
    counts = np.diff(np.r_[starts, s_idx.size])
    vox = s_idx[starts]
    o, a = out[vox].copy(), acc[vox].copy()
    sv = vals[order]
    sw = None if wts is None else wts[order]
    active = np.arange(starts.size)
    for k in range(int(counts.max())):
        active = active[counts[active] > k]
        pos = starts[active] + k
        o[active], a[active] = step(o[active], a[active], sv[pos], None if sw is None else sw[pos])
    out[vox] = o
    acc[vox] = a


def nearest_mean_step(o, a, v, _w):
    """PLUS NN MEAN on integers: truncating running mean; recursive 255/256 filter once saturated."""
    ok = a <= ACC_THRESHOLD
    newa = a + ACC_UNIT
    mean = (v * ACC_UNIT + o * a) // np.where(ok, newa, 1)
    sat = (0.99609375 * v + 0.00390625 * o).astype(np.int64)  # PLUS's (T) cast truncates
    return np.where(ok, mean, sat), np.where(ok, np.minimum(newa, ACC_MAX), a)


def linear_mean_step(o, a, v, w):
    """PLUS LINEAR MEAN in 18.14 fixed point (weights ``w`` are fixed-point integers)."""
    r = a * (FIXED_ONE // ACC_UNIT)  # fixed(acc / 256)
    den = w + r
    q = np.rint((w * v + r * o) / den * FIXED_ONE).astype(np.int64)  # fixed / fixed -> fixed
    new_o = (q + FIXED_HALF) >> FIXED_BITS
    new_a = den * ACC_UNIT  # still fixed point
    acc = np.where(new_a >= ACC_MAX * FIXED_ONE, ACC_MAX, (new_a + FIXED_HALF) >> FIXED_BITS)
    return new_o, acc
