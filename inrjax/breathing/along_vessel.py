"""Breathing motion of the anatomy from the images themselves: along the vessel and in depth
(issue 10).

The motion model's fit learns the anteroposterior part of the breathing motion ``w`` but
not the craniocaudal part: a shift along a tube changes little of what the aorta's
transverse section looks like, and where it does (an aneurysm neck) a gradient fit is not
convex in it. The tissue around the aorta, though, is not uniform along the body (echo
texture, vertebral bodies and discs, bowel gas), and it moves with the aorta.

This is a direct, global estimate. A frame at probe position ``y_i`` along the sweep axis
and breathing state ``s_i`` (mm) images the rest anatomy at

    y_rest_i = y_i - c s_i,        depth_rest = depth - a s_i (AP component, world),

with ``c`` (mm/mm) the anatomy's shift along the sweep axis and ``a`` (mm/mm) its shift along
the anterior axis per mm of breathing state (the probe rides the skin, which moves by about
``s``; the anatomy moves less). Each frame is summarised by the mean intensity over a few
bands of *rest* depth (so the bands follow the anatomy for the candidate ``a``) in the
central columns; the shallow part (the abdominal wall, which conforms to the probe face)
is left out. At the right ``(c, a)`` the inhale frames (upper half of ``s``) are predicted
by the exhale frames (lowest 30 %) at the same rest position: a kernel regression on
``y_rest`` from exhale sources to inhale targets. Predicting inhale from exhale (never a
frame from its own neighbours in time) matters: a frame's neighbours in time look alike
whatever the anatomy does, which would favour ``c = 0``.

The estimate is the grid point with the smallest residual; ``gain`` is how much lower it is
than the best residual at ``c = 0`` (relative); below ``min_gain`` it is not used. On 21
simulated sweeps (13 used to design it, 8 held out) every estimate had the right sign and
was within 0.35 mm/mm of the truth (``python -m experiments.along_vessel``).

Hand-written: no library fits a displacement to a kernel-regression residual, and the whole
search is ~80 kernels of ``[targets, sources]`` applied to ~11 x 32 features.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class AlongVesselEstimate:
    """Result of :func:`estimate_along_vessel`.

    Attributes:
      c: shift of the anatomy along ``axis`` per mm of breathing state (mm/mm), the grid's best.
      ap: shift of the anatomy along ``ap_direction`` per mm of breathing state (mm/mm).
      axis: ``[3]`` unit sweep direction (world), first frame to last.
      ap_direction: ``[3]`` unit anterior direction (world) the breathing state is measured along.
      gain: ``(residual(c=0) - min) / residual(c=0)`` (0: moving the frames explains nothing).
      informative: ``gain >= min_gain``.
      grid: ``[G]`` the candidates of ``c``; ap_grid: ``[A]`` those of ``ap``.
      residual: ``[A, G]`` the residuals of every candidate pair.
      frames: how many frames entered (valid, with an aorta mask).
    """

    c: float
    ap: float
    axis: np.ndarray
    ap_direction: np.ndarray
    gain: float
    informative: bool
    grid: np.ndarray
    ap_grid: np.ndarray
    residual: np.ndarray
    frames: int

    @property
    def w(self) -> np.ndarray:
        """``[3]`` world displacement per mm of breathing state, ``c axis + ap ap_direction``
        (0 if not informative)."""
        return self.c * self.axis + self.ap * self.ap_direction if self.informative else np.zeros(3)


def sweep_axis(W_T_I: np.ndarray) -> np.ndarray:
    """``[3]`` unit direction of the probe's travel, first frame's image origin to the last's."""
    d = np.asarray(W_T_I[-1, :3, 3] - W_T_I[0, :3, 3], np.float64)
    n = np.linalg.norm(d)
    if not n > 0:
        raise ValueError("sweep axis: the first and last frames are at the same place")
    return d / n


def rest_depth_bands(frames: np.ndarray, W_T_I: np.ndarray, shift_mm: np.ndarray, *, bands: int = 8,
                     columns: int = 4, depth_range: tuple[float, float] = (0.3, 0.9)) -> np.ndarray:
    """``[N, bands * columns]`` mean intensity of each frame over bands of rest depth.

    Row ``v`` of frame ``i`` lies at rest depth ``t_i(v) = (o_i + v V_i - d_i) . e`` along the
    frames' mean image-down direction ``e`` (``o_i``, ``V_i``: origin and row step of
    ``W_T_I[i]``; ``d_i``: the anatomy's displacement in that frame, mm). The bands split the
    depth range every frame covers between fractions ``depth_range`` of its height; the
    columns split the central half of the width. Fractional rows are handled exactly
    (linear interpolation of cumulative row sums).

    Args:
      frames: ``[N, H, W]`` intensities.
      W_T_I: ``[N, 4, 4]`` pixel -> world mm.
      shift_mm: ``[N, 3]`` anatomy displacement (world mm) in each frame.
    Raises:
      ValueError: the frames' depth windows do not overlap.
    """
    n, h, w = frames.shape
    e = W_T_I[:, :3, 1].mean(0)
    e = e / np.linalg.norm(e)
    step = W_T_I[:, :3, 1] @ e  # [N] mm per row along e
    shift_e = np.asarray(shift_mm, np.float64) @ e  # [N] along e
    t0 = W_T_I[:, :3, 3] @ e - shift_e  # [N] rest depth of row 0 (pixel centre)
    top = (t0 + step * depth_range[0] * h).max()
    bottom = (t0 + step * depth_range[1] * h).min()
    if not bottom > top:
        raise ValueError(f"rest_depth_bands: the frames share no depth window between fractions {depth_range} "
                         f"of their height (anatomy shifts up to {np.ptp(shift_e):.1f} mm)")
    edges = np.linspace(top, bottom, bands + 1)
    c0, c1 = w // 4, w // 4 + (w // 2) // columns * columns
    col_means = frames[:, :, c0:c1].reshape(n, h, columns, -1).mean(3)  # [N, H, columns]
    cum = np.concatenate([np.zeros((n, 1, columns)), np.cumsum(col_means, 1)], 1)  # rows < r
    rows = np.clip((edges[None, :] - t0[:, None]) / step[:, None] + 0.5, 0.0, h)  # [N, bands + 1]
    r0 = np.minimum(np.floor(rows).astype(int), h - 1)
    frac = (rows - r0)[..., None]
    i = np.arange(n)[:, None]
    at = cum[i, r0] * (1.0 - frac) + cum[i, r0 + 1] * frac
    return (np.diff(at, axis=1) / np.diff(rows, axis=1)[..., None]).reshape(n, -1)


def _exhale_to_inhale_residual(y: np.ndarray, features: np.ndarray, target: np.ndarray, source: np.ndarray,
                               bandwidth_mm: float) -> np.ndarray:
    """``[F]`` mean squared residual of predicting the ``target`` frames' ``features [N, F]``
    by a Gaussian kernel regression on ``y [N]`` (mm) over the ``source`` frames."""
    k = np.exp(-0.5 * ((y[target, None] - y[None, source]) / bandwidth_mm) ** 2)
    ks = k.sum(1)
    has = ks > 1e-6
    if not has.any():
        return np.full(features.shape[1], np.inf)
    pred = (k[has] @ features[source]) / ks[has, None]
    return np.mean((features[target][has] - pred) ** 2, 0)


def estimate_along_vessel(frames: np.ndarray, labels: np.ndarray, W_T_I: np.ndarray, breath_mm: np.ndarray,
                          valid: np.ndarray | None = None, *, grid=None, ap_grid=None,
                          ap_direction=(0.0, 0.0, 1.0), bandwidth_mm: float = 0.75,
                          exhale_quantile: float = 0.3, inhale_quantile: float = 0.5,
                          min_gain: float = 0.1, min_pixels: int = 20) -> AlongVesselEstimate:
    """Estimate the anatomy's breathing shift along the sweep axis (and along AP) from the images.

    Args:
      frames: ``[N, H, W]`` intensities.
      labels: ``[N, H, W]`` int segmentation (``> 0`` = aorta); frames without an aorta are left out.
      W_T_I: ``[N, 4, 4]`` pixel -> world mm.
      breath_mm: ``[N]`` breathing state, mm (0 at exhale).
      valid: ``[N]`` bool frames to use (default all).
      grid: candidate ``c`` values, mm/mm (default -2 to 2 by 0.05; must hold 0).
      ap_grid: candidate ``ap`` values, mm/mm (default 0 to 1 by 0.1).
      ap_direction: ``[3]`` anterior direction in ``W`` (the breathing state's axis).
      bandwidth_mm: kernel width along the vessel, mm.
      exhale_quantile, inhale_quantile: frames with ``s`` at most the first quantile predict
        those with ``s`` at least the second.
      min_gain: the relative gain over ``c = 0`` below which the estimate is not used.
      min_pixels: frames with a smaller mask are left out (the aorta missed).
    Raises:
      ValueError: shapes disagree, the grid lacks 0, or fewer than 10 frames carry an aorta mask.
    """
    frames, labels = np.asarray(frames, np.float64), np.asarray(labels)
    W_T_I, s = np.asarray(W_T_I, np.float64), np.asarray(breath_mm, np.float64)
    n = len(labels)
    if frames.shape != labels.shape or W_T_I.shape != (n, 4, 4) or s.shape != (n,):
        raise ValueError(f"estimate_along_vessel: frames {frames.shape}, labels {labels.shape}, W_T_I "
                         f"{W_T_I.shape}, breath_mm {s.shape} do not describe the same {n} frames")
    valid = np.ones(n, bool) if valid is None else np.asarray(valid, bool)
    grid = np.round(np.arange(-2.0, 2.0 + 1e-9, 0.05), 10) if grid is None else np.asarray(grid, np.float64)
    ap_grid = np.round(np.arange(0.0, 1.0 + 1e-9, 0.1), 10) if ap_grid is None else np.asarray(ap_grid, np.float64)
    if not np.any(grid == 0.0):
        raise ValueError("estimate_along_vessel: the grid of c must contain 0 (the no-motion reference)")
    ap_dir = np.asarray(ap_direction, np.float64) / np.linalg.norm(ap_direction)
    area_px = (labels > 0).sum((1, 2))
    use = np.flatnonzero(valid & (area_px >= min_pixels) & np.isfinite(s))
    if len(use) < 10:
        raise ValueError(f"estimate_along_vessel: only {len(use)} frames carry an aorta mask of at least "
                         f"{min_pixels} pixels; need 10")
    axis = sweep_axis(W_T_I[use])
    y, su = W_T_I[use, :3, 3] @ axis, s[use]
    lo, hi = np.quantile(su, [exhale_quantile, inhale_quantile])
    source, target = su <= lo, su >= hi
    if not (hi > lo and source.any() and target.any()):
        raise ValueError(f"estimate_along_vessel: the breathing state does not vary (s from {su.min():.2f} "
                         f"to {su.max():.2f} mm): no inhale frames to compare with exhale ones")
    feats = []
    for a in ap_grid:  # the anatomy moves by a s along ap_dir
        f = rest_depth_bands(frames[use], W_T_I[use], a * su[:, None] * ap_dir)
        feats.append((f - f.mean(0)) / np.maximum(f.std(0), 1e-9))
    feats = np.concatenate(feats, 1)  # [n, A * F]
    per = [_exhale_to_inhale_residual(y - c * su, feats, target, source, bandwidth_mm) for c in grid]
    res = np.stack(per, 1).reshape(len(ap_grid), -1, len(grid)).mean(1)  # [A, G]
    ia, ic = np.unravel_index(int(np.argmin(res)), res.shape)
    at_zero = float(res[:, np.flatnonzero(grid == 0.0)[0]].min())
    gain = (at_zero - float(res[ia, ic])) / at_zero if at_zero > 0 else 0.0
    return AlongVesselEstimate(c=float(grid[ic]), ap=float(ap_grid[ia]), axis=axis, ap_direction=ap_dir,
                               gain=gain, informative=bool(gain >= min_gain), grid=grid, ap_grid=ap_grid,
                               residual=res, frames=len(use))
