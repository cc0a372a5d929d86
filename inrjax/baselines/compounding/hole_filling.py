"""PLUS's ``vtkPlusFillHolesInVolume``: filling the voxels no pixel was pasted into.

A voxel is a hole where its accumulation is 0. Each hole takes the value of the first
configured :class:`HoleFillingElement` that succeeds there, computed from the un-filled
volume: STICK (interpolation along the best of 13 straight sticks through the hole),
GAUSSIAN, GAUSSIAN_ACCUMULATION (weighted by the accumulation), DISTANCE_WEIGHT_INVERSE or
NEAREST_NEIGHBOR kernels. Volumes are ``[nz, ny, nx]``; kernel sizes are in voxels.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Sequence

import numpy as np

HOLE_FILLING_KINDS = ("STICK", "GAUSSIAN", "GAUSSIAN_ACCUMULATION", "DISTANCE_WEIGHT_INVERSE", "NEAREST_NEIGHBOR")


@dataclasses.dataclass(frozen=True)
class HoleFillingElement:
    """One ``HoleFillingElement`` of PLUS (units: voxels).

    Attributes:
      kind: ``STICK``, ``GAUSSIAN``, ``GAUSSIAN_ACCUMULATION``, ``DISTANCE_WEIGHT_INVERSE``
        or ``NEAREST_NEIGHBOR``.
      size: kernel edge length (odd), for the kernel kinds.
      stdev: Gaussian standard deviation, voxels.
      min_ratio: fraction of known voxels in the kernel that must be exceeded.
      stick_length_limit: STICK: longest stick (hole + both ends), voxels.
      num_sticks: STICK: number of best sticks averaged.
    """

    kind: str
    size: int = 3
    stdev: float = 1.0
    min_ratio: float = 0.0
    stick_length_limit: int = 9
    num_sticks: int = 1

    @classmethod
    def gaussian_mm(cls, spacing_mm: float, half_width_mm: float = 2.0, stdev_mm: float = 1.0,
                    min_ratio: float = 0.1) -> "HoleFillingElement":
        """A ``GAUSSIAN`` element sized in mm, so the same gaps fill at any output spacing
        (PLUS sizes its kernels in voxels). At 1 mm spacing: size 5, stdev 1 voxel."""
        if not spacing_mm > 0:
            raise ValueError(f"spacing_mm must be positive, got {spacing_mm}")
        return cls(kind="GAUSSIAN", size=2 * max(1, int(round(half_width_mm / spacing_mm))) + 1,
                   stdev=stdev_mm / spacing_mm, min_ratio=min_ratio)

    @classmethod
    def from_plus(cls, attrs: dict[str, str]) -> "HoleFillingElement":
        """The element of a PLUS ``HoleFillingElement``'s XML attributes (PLUS's defaults)."""
        kind = attrs.get("Type", "").upper()
        if kind not in HOLE_FILLING_KINDS:
            raise ValueError(f"HoleFillingElement Type {attrs.get('Type')!r} is not supported")
        return cls(
            kind=kind,
            size=int(attrs.get("Size", 3)),
            stdev=float(attrs.get("Stdev", 1.0)),
            min_ratio=float(attrs.get("MinimumKnownVoxelsRatio", 0.0)),
            stick_length_limit=int(attrs.get("StickLengthLimit", 9)),
            num_sticks=int(attrs.get("NumberOfSticksToUse", 1)),
        )


_STICKS = np.array(
    [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [1, 0, 1], [0, 1, 1], [1, -1, 0], [1, 0, -1], [0, 1, -1],
     [1, 1, 1], [-1, 1, 1], [1, -1, 1], [-1, -1, 1]]
)  # PLUS's 13 stick directions (x, y, z), in its order


def _shifted(arr: np.ndarray, d: tuple[int, int, int], fill) -> np.ndarray:
    """``out[z, y, x] = arr[z + dz, y + dy, x + dx]``, ``fill`` outside the array."""
    out = np.full_like(arr, fill)
    src, dst = [], []
    for s, n in zip((d[2], d[1], d[0]), arr.shape):
        src.append(slice(max(s, 0), n + min(s, 0)))
        dst.append(slice(max(-s, 0), n - max(s, 0)))
    out[tuple(dst)] = arr[tuple(src)]
    return out


def _fill_sticks(vol: np.ndarray, known: np.ndarray, el: HoleFillingElement):
    limit = el.stick_length_limit
    values, weights = [], []
    for d in _STICKS:
        d = tuple(int(v) for v in d)
        fwd = np.zeros(vol.shape, np.int64)
        fwd_val = np.zeros(vol.shape, np.float64)
        for j in range(1, limit):  # PLUS: j + 1 <= limit
            k = _shifted(known, (d[0] * j, d[1] * j, d[2] * j), False) & (fwd == 0)
            fwd[k] = j
            fwd_val[k] = _shifted(vol, (d[0] * j, d[1] * j, d[2] * j), 0)[k]
        rvs = np.zeros(vol.shape, np.int64)
        rvs_val = np.zeros(vol.shape, np.float64)
        for j in range(1, limit - 1):  # PLUS: j + fwd + 1 <= limit
            k = _shifted(known, (-d[0] * j, -d[1] * j, -d[2] * j), False) & (rvs == 0) & (fwd > 0) & (j + fwd + 1 <= limit)
            rvs[k] = j
            rvs_val[k] = _shifted(vol, (-d[0] * j, -d[1] * j, -d[2] * j), 0)[k]
        good = (fwd > 0) & (rvs > 0)
        total = (fwd + rvs + 1).astype(np.float64)
        w_fwd = (rvs + 1) / total
        w_rvs = 1.0 - w_fwd
        value = w_rvs * rvs_val + w_fwd * fwd_val
        if np.issubdtype(vol.dtype, np.integer):
            value = np.trunc(value)  # PLUS stores each stick's value as T
        weights.append(np.where(good, 1.0 / (total * math.sqrt(float(np.dot(d, d)))), 0.0))
        values.append(value)
    weights = np.stack(weights)
    values = np.stack(values)
    used = np.zeros(vol.shape, np.int64)
    s_wv = np.zeros(vol.shape)
    s_w = np.zeros(vol.shape)
    for _ in range(el.num_sticks):  # each round takes every stick tied at the best weight
        best = weights.max(axis=0)
        go = (used < el.num_sticks) & (best > 0)
        for i in range(len(_STICKS)):
            take = go & (weights[i] == best)
            s_wv = np.where(take, s_wv + values[i] * weights[i], s_wv)
            s_w = np.where(take, s_w + weights[i], s_w)
            used += take
            weights[i] = np.where(take, 0.0, weights[i])
    ok = s_w != 0
    return np.where(ok, s_wv / np.where(ok, s_w, 1.0), 0.0), ok


def _kernel(el: HoleFillingElement) -> np.ndarray:
    """PLUS's float32 kernel ``[size, size, size]`` (z, y, x) for GAUSSIAN* and DISTANCE_WEIGHT_INVERSE."""
    rng = (el.size - 1) / 2.0
    g = np.arange(el.size, dtype=np.float64) - rng
    zz, yy, xx = np.meshgrid(g, g, g, indexing="ij")
    if el.kind == "DISTANCE_WEIGHT_INVERSE":
        d = np.sqrt((xx * xx + yy * yy + zz * zz).astype(np.float32))
        with np.errstate(divide="ignore"):
            return np.where(d > 0, 1.0 / np.where(d > 0, d, 1), 0.0).astype(np.float32)
    div = np.float32(el.stdev) ** 2 * 2.0
    term = (2 * math.pi) ** 1.5 * float(np.float32(el.stdev)) ** 3
    return (np.float32(1.0) / np.float32(term) * np.exp(-(xx**2 / div + yy**2 / div + zz**2 / div))).astype(np.float32)


def _fill_kernel(vol, known, acc, el: HoleFillingElement):
    from scipy import ndimage  # correlation with zero padding = PLUS's bounds-checked loops

    kn = known.astype(np.float64)
    count = ndimage.correlate(kn, np.ones((el.size,) * 3), mode="constant")
    if el.kind == "NEAREST_NEIGHBOR":
        s_v = np.zeros(vol.shape)
        s_n = np.zeros(vol.shape)
        for r in range(1, (el.size - 1) // 2 + 1):
            box = np.ones((2 * r + 1,) * 3)
            c = ndimage.correlate(kn, box, mode="constant")
            s = ndimage.correlate(vol * kn, box, mode="constant")
            take = (s_n == 0) & (c > 0)
            s_v = np.where(take, s, s_v)
            s_n = np.where(take, c, s_n)
        ok = (s_n > 0) & (s_n / el.size**3 > el.min_ratio)
        return np.where(ok, s_v / np.where(ok, s_n, 1), 0.0), ok
    k = _kernel(el).astype(np.float64)
    wgt = kn * (acc.astype(np.float64) if el.kind == "GAUSSIAN_ACCUMULATION" else 1.0)
    s_w = ndimage.correlate(wgt, k, mode="constant")
    s_v = ndimage.correlate(vol * wgt, k, mode="constant")
    ok = (s_w != 0) & (count / el.size**3 > el.min_ratio)
    return np.where(ok, s_v / np.where(ok, s_w, 1.0), 0.0), ok


def fill_holes(volume: np.ndarray, accumulation: np.ndarray, elements: Sequence[HoleFillingElement]) -> np.ndarray:
    """PLUS ``vtkPlusFillHolesInVolume``: voxels with accumulation 0 get the value of the
    first element that succeeds, computed from the un-filled volume; others are copied.

    Args:
      volume: ``[nz, ny, nx]`` reconstructed volume. accumulation: same shape, uint16.
    Returns:
      the filled volume, same dtype (integer results truncated, as PLUS's ``(T)`` cast).
    """
    known = accumulation != 0
    src = volume.astype(np.float64)
    out = volume.copy()
    todo = ~known
    for el in elements:
        if not todo.any():
            break
        if el.kind == "STICK":
            val, ok = _fill_sticks(src, known, el)
        else:
            val, ok = _fill_kernel(src, known, accumulation, el)
        take = todo & ok
        if np.issubdtype(volume.dtype, np.integer):
            val = np.trunc(val)
        out[take] = val[take].astype(volume.dtype)
        todo &= ~ok
    out[todo] = 0
    return out

