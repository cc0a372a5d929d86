"""Breathing motion along the vessel, from the segmentation's calibre (issue 10).

The motion model's fit learns the anteroposterior part of the breathing motion ``w`` but
not the craniocaudal part: a shift along a tube changes little of what a transverse slice
sees. Where it does change something is where the calibre changes (an aneurysm neck), and
there a gradient fit is not convex in it (the gated reference has gaps every breath).

This is a direct, global estimate instead. A frame at probe position ``y_i`` along the
sweep axis and breathing state ``s_i`` (mm) images the rest anatomy at

    y_rest_i(c) = y_i - c s_i,

with ``c`` (mm/mm) the anatomy's shift along the sweep axis per mm of breathing state. The
sweep passes each rest position several times, in different breaths; at the right ``c``
the aorta's cross-section area is a smooth function of ``y_rest``. The estimate is the ``c``
of a grid whose leave-one-out kernel regression of the (standardised) area on ``y_rest``
leaves the smallest residual, frames within ``exclude_frames`` of each other (the same
breath) not explaining each other. A sweep along a uniform tube has no such minimum: its
``gain`` (how much lower the best residual is than the residual at ``c = 0``, relative)
says whether the estimate is informative; below ``min_gain`` it is not used. Hand-written: no library
fits a displacement to a kernel-regression residual, and the whole search is ~40 passes of
an ``[N, N]`` kernel.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class AlongVesselEstimate:
    """Result of :func:`estimate_along_vessel`.

    Attributes:
      c: shift of the anatomy along ``axis`` per mm of breathing state (mm/mm), the grid's best.
      axis: ``[3]`` unit sweep direction (world), first frame to last.
      gain: ``(residual(c=0) - min) / residual(c=0)`` (0: moving the frames explains nothing).
      informative: ``gain >= min_gain``.
      grid: ``[G]`` the candidates of ``c``; residual: ``[G]`` their leave-one-out residuals.
      frames: how many frames entered (valid, with an aorta mask).
    """

    c: float
    axis: np.ndarray
    gain: float
    informative: bool
    grid: np.ndarray
    residual: np.ndarray
    frames: int

    @property
    def w(self) -> np.ndarray:
        """``[3]`` world displacement per mm of breathing state: ``c * axis`` (0 if not informative)."""
        return self.c * self.axis if self.informative else np.zeros(3)


def sweep_axis(W_T_I: np.ndarray) -> np.ndarray:
    """``[3]`` unit direction of the probe's travel, first frame's image origin to the last's."""
    d = np.asarray(W_T_I[-1, :3, 3] - W_T_I[0, :3, 3], np.float64)
    n = np.linalg.norm(d)
    if not n > 0:
        raise ValueError("sweep axis: the first and last frames are at the same place")
    return d / n


def loo_residual(y: np.ndarray, f: np.ndarray, bandwidth_mm: float, exclude_frames: int) -> float:
    """Mean squared leave-one-out residual of a Gaussian kernel regression of ``f [n]`` on
    ``y [n]`` (mm), frames closer than ``exclude_frames`` in order not used for each other."""
    k = np.exp(-0.5 * ((y[:, None] - y[None, :]) / bandwidth_mm) ** 2)
    idx = np.arange(len(y))
    k[np.abs(idx[:, None] - idx[None, :]) < max(exclude_frames, 1)] = 0.0
    ks = k.sum(1)
    has = ks > 1e-6
    if not has.any():
        return float("inf")
    pred = (k @ f)[has] / ks[has]
    return float(np.mean((f[has] - pred) ** 2))


def estimate_along_vessel(labels: np.ndarray, W_T_I: np.ndarray, breath_mm: np.ndarray,
                          valid: np.ndarray | None = None, *, grid=None, bandwidth_mm: float = 0.75,
                          exclude_frames: int = 4, min_gain: float = 0.1,
                          min_pixels: int = 20) -> AlongVesselEstimate:
    """Estimate the anatomy's breathing shift along the sweep axis from mask areas.

    Args:
      labels: ``[N, H, W]`` int segmentation (``> 0`` = aorta).
      W_T_I: ``[N, 4, 4]`` pixel -> world mm.
      breath_mm: ``[N]`` breathing state, mm (0 at exhale).
      valid: ``[N]`` bool frames to use (default all).
      grid: candidate ``c`` values, mm/mm (default -2 to 2 by 0.05; must hold 0).
      bandwidth_mm: kernel width along the vessel, mm.
      exclude_frames: frames this close in order do not explain each other.
      min_gain: the relative gain over ``c = 0`` below which the estimate is not used.
      min_pixels: frames with a smaller mask are left out (the aorta missed).
    Raises:
      ValueError: shapes disagree, or fewer than 10 frames carry an aorta mask.
    """
    labels, W_T_I, s = np.asarray(labels), np.asarray(W_T_I, np.float64), np.asarray(breath_mm, np.float64)
    n = len(labels)
    if W_T_I.shape != (n, 4, 4) or s.shape != (n,):
        raise ValueError(f"estimate_along_vessel: labels {labels.shape}, W_T_I {W_T_I.shape}, breath_mm "
                         f"{s.shape} do not describe the same {n} frames")
    valid = np.ones(n, bool) if valid is None else np.asarray(valid, bool)
    grid = np.round(np.arange(-2.0, 2.0 + 1e-9, 0.05), 10) if grid is None else np.asarray(grid, np.float64)
    if not np.any(grid == 0.0):
        raise ValueError("estimate_along_vessel: the grid of c must contain 0 (the no-motion reference)")
    area_px = (labels > 0).sum((1, 2))
    use = np.flatnonzero(valid & (area_px >= min_pixels) & np.isfinite(s))
    if len(use) < 10:
        raise ValueError(f"estimate_along_vessel: only {len(use)} frames carry an aorta mask of at least "
                         f"{min_pixels} pixels; need 10")
    axis = sweep_axis(W_T_I[use])
    y = W_T_I[use, :3, 3] @ axis
    f = area_px[use].astype(np.float64)
    f = (f - f.mean()) / max(f.std(), 1e-9)
    res = np.array([loo_residual(y - c * s[use], f, bandwidth_mm, exclude_frames) for c in grid])
    best = int(np.argmin(res))
    at_zero = float(res[np.flatnonzero(grid == 0.0)[0]])
    gain = (at_zero - float(res[best])) / at_zero if at_zero > 0 else 0.0
    return AlongVesselEstimate(c=float(grid[best]), axis=axis, gain=gain, informative=gain >= min_gain,
                               grid=grid, residual=res, frames=len(use))
