"""Pasting tracked frames into a volume as PLUS's ``vtkPlusPasteSliceIntoVolume`` does (numpy).

Semantics copied from PLUS (optimised path), so a reconstruction reproduces PLUS's own output
(regression volumes in ``shared/data/plus``):

- Pixel -> voxel index: ``M = grid.index_T_world() @ ImageToReference`` (image spacing 1).
  With ``Optimization=FULL`` PLUS evaluates it in 18.14 fixed point
  (:mod:`~inrjax.baselines.compounding.fixed_point`); we emulate this bit for bit
  (``fixed_point=True``), otherwise float64.
- Nearest neighbour: voxel ``round(p)`` (ties up). Linear: "reverse trilinear" splat to the
  8 voxels around ``p`` (:mod:`~inrjax.baselines.compounding.trilinear`), only when all 8 lie
  inside the grid. MAXIMUM / LATEST with LINEAR only touch corners of weight >= 0.125.
- MEAN on uint8 frames is PLUS's running integer mean in processing order (frame, row,
  column): ``out = (256 in + acc out) // (acc + 256)`` (NN) with accumulation ``acc`` in
  units of 1/256 pixel, saturating at 255 pixels; LINEAR uses PLUS's fixed-point weights
  (:mod:`~inrjax.baselines.compounding.running_mean`). On float frames MEAN is the exact
  (weighted) mean instead.
- Output: same dtype as the frames (uint8 here), 0 = never written, and the accumulation
  buffer (uint16); hole filling (:mod:`~inrjax.baselines.compounding.hole_filling`) follows
  when the options ask for it.

Volumes are ``[nz, ny, nx]`` (:attr:`inrjax.grid.Grid.zyx_shape`, the order of
``SimpleITK.GetArrayFromImage``).
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np

from inrjax.baselines.compounding.fixed_point import (
    ACC_MAX,
    ACC_UNIT,
    FIXED_BITS,
    FIXED_HALF,
    FIXED_ONE,
    MIN_CORNER_WEIGHT,
    plus_floor,
)
from inrjax.baselines.compounding.hole_filling import fill_holes
from inrjax.baselines.compounding.image_mask import pixel_mask
from inrjax.baselines.compounding.options import CompoundingOptions
from inrjax.baselines.compounding.output_grid import auto_grid
from inrjax.baselines.compounding.running_mean import linear_mean_step, nearest_mean_step, run_sequential
from inrjax.baselines.compounding.trilinear import corner_weights
from inrjax.grid import Grid


@dataclasses.dataclass
class CompoundedVolume:
    """Result of :func:`compound`.

    Attributes:
      volume: ``[nz, ny, nx]``, dtype of the frames (uint8 grey levels, or float32), 0 = empty.
      accumulation: ``[nz, ny, nx]`` uint16, PLUS accumulation buffer (256 = one pixel), before hole filling.
      grid: the voxel grid.
    """

    volume: np.ndarray
    accumulation: np.ndarray
    grid: Grid


class PastePlan(NamedTuple):
    """What a reconstruction pastes, for :func:`compound` and the JAX path alike.

    Attributes:
      W_T_I: ``[N, 4, 4]`` float64, image pixel ``(x, y, 0, 1)`` -> world mm.
      use: ``[N]`` bool: the valid frames, every ``skip_interval``-th of them.
      grid: the output grid (the one given, else ``auto_grid`` fitted to the used frames).
      xs, ys: ``[K]`` int columns and rows of the pasted pixels (:func:`pixel_mask`), in
        raster order: PLUS's processing order.
    """

    W_T_I: np.ndarray
    use: np.ndarray
    grid: Grid
    xs: np.ndarray
    ys: np.ndarray


def plan_paste(
    frames_shape: tuple[int, int, int], W_T_I, valid, options: CompoundingOptions, grid: Grid | None
) -> PastePlan:
    """The :class:`PastePlan` of frames ``[N, H, W]`` (arguments as :func:`compound`)."""
    n_frames, h, w = frames_shape
    W_T_I = np.asarray(W_T_I, np.float64)
    valid = np.ones(n_frames, bool) if valid is None else np.asarray(valid, bool)
    use = valid & (np.arange(n_frames) % options.skip_interval == 0)
    grid = grid or auto_grid(W_T_I, use, (h, w), options)
    ys, xs = np.nonzero(pixel_mask((h, w), options))
    return PastePlan(W_T_I, use, grid, xs, ys)


def _first_per_group(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unique keys and the index of each key's first occurrence (in array order)."""
    uniq, first = np.unique(keys, return_index=True)
    return uniq, first


def compound(
    frames: np.ndarray,
    W_T_I: np.ndarray,
    valid: np.ndarray | None = None,
    options: CompoundingOptions = CompoundingOptions(),
    grid: Grid | None = None,
) -> CompoundedVolume:
    """Reconstruct a volume from tracked frames, as PLUS's volume reconstructor does.

    Args:
      frames: ``[N, H, W]`` uint8 (PLUS integer semantics) or float (exact means).
      W_T_I: ``[N, 4, 4]`` image pixel ``(x, y, 0, 1)`` -> world mm (PLUS ``ImageToReference``).
      valid: ``[N]`` bool; invalid frames are skipped (default: all valid).
      options: reconstruction settings (see :class:`CompoundingOptions`).
      grid: output grid; default
        :func:`~inrjax.baselines.compounding.output_grid.auto_grid`.
    Returns:
      :class:`CompoundedVolume` with the volume in the dtype of ``frames``.
    """
    frames = np.asarray(frames)
    W_T_I, use, grid, xs, ys = plan_paste(frames.shape, W_T_I, valid, options, grid)
    nx, ny, nz = grid.shape
    integer = np.issubdtype(frames.dtype, np.integer)
    vol = np.zeros(nx * ny * nz, np.int64 if integer else np.float64)
    acc = np.zeros(nx * ny * nz, np.int64)
    wsum = None if integer else np.zeros(nx * ny * nz)
    fixed = options.fixed_point
    linear = options.interpolation == "LINEAR"
    mode = options.compounding
    min_w = MIN_CORNER_WEIGHT * FIXED_ONE if fixed else MIN_CORNER_WEIGHT
    to_index = grid.index_T_world()
    for i in np.flatnonzero(use):
        M = to_index @ W_T_I[i]
        vals_all = frames[i][ys, xs]
        keep = np.ones(vals_all.shape, bool)
        if options.pixel_rejection_threshold is not None:
            keep = vals_all >= options.pixel_rejection_threshold
        px, py = xs[keep].astype(np.int64), ys[keep].astype(np.int64)
        vals = vals_all[keep].astype(np.int64 if integer else np.float64)
        if fixed:
            Mi = np.rint(M[:3] * FIXED_ONE).astype(np.int64)  # PLUS fixed(double): round half even
            p = Mi[:, 3:4] + py[None] * Mi[:, 1:2] + px[None] * Mi[:, 0:1]
        else:
            p = (M[:3, 3:4] + py[None] * M[:3, 1:2]) + px[None] * M[:3, 0:1]
        if not linear:
            if fixed:
                v = (p + FIXED_HALF) >> FIXED_BITS
            else:
                v = plus_floor(p + 0.5)
            inside = ((v >= 0) & (v < np.array([[nx], [ny], [nz]]))).all(axis=0)
            idx = ((v[2] * ny + v[1]) * nx + v[0])[inside]
            val = vals[inside]
            if mode == "MAXIMUM":
                np.maximum.at(vol, idx, val)
                acc[idx] = ACC_UNIT
            elif mode == "LATEST":
                uniq, last = _first_per_group(idx[::-1])
                vol[uniq] = val[::-1][last]
                acc[uniq] = ACC_UNIT
            elif integer:
                run_sequential(idx, val, None, vol, acc, nearest_mean_step)
            else:
                vol += np.bincount(idx, val, vol.size)
                wsum += np.bincount(idx, None, vol.size)
            continue
        cidx, cw, inside = corner_weights(p, fixed, grid.shape)
        # contributions in PLUS order: pixel by pixel, corners j = 7 .. 0
        cidx, cw = cidx[::-1, inside].T.reshape(-1), cw[::-1, inside].T.reshape(-1)
        cval = np.repeat(vals[inside], 8)
        if mode in ("MAXIMUM", "LATEST"):
            sel = cw >= min_w
            cidx, cw, cval = cidx[sel], cw[sel], cval[sel]
            if mode == "MAXIMUM":
                frame_max = np.zeros_like(vol)
                np.maximum.at(frame_max, cidx, cval)
                up = cval == frame_max[cidx]
                up &= cval > vol[cidx]  # PLUS replaces only on a strictly larger value
                uniq, first = _first_per_group(cidx[up])
                vol[uniq] = cval[up][first]
                wf = cw[up][first]
            else:
                uniq, last = _first_per_group(cidx[::-1])
                vol[uniq] = cval[::-1][last]
                wf = cw[::-1][last]
            acc[uniq] = (wf * ACC_UNIT + FIXED_HALF) >> FIXED_BITS if fixed else np.rint(wf * ACC_UNIT)
        elif integer and fixed:
            nz_w = cw != 0
            run_sequential(cidx[nz_w], cval[nz_w], cw[nz_w], vol, acc, linear_mean_step)
        else:
            wf = cw.astype(np.float64) / (FIXED_ONE if fixed else 1.0)
            vol_w = np.bincount(cidx, wf * cval, vol.size)
            if integer:  # float64 path for non-FULL integer frames: weighted mean, rounded
                vol_w += vol * (acc / ACC_UNIT)
                wtot = acc / ACC_UNIT + np.bincount(cidx, wf, vol.size)
                vol = np.where(wtot > 0, np.floor(vol_w / np.maximum(wtot, 1e-300) + 0.5), vol).astype(np.int64)
                acc = np.minimum(np.rint(wtot * ACC_UNIT), ACC_MAX).astype(np.int64)
            else:
                vol += vol_w
                wsum += np.bincount(cidx, wf, vol.size)
    if not integer and mode == "MEAN":
        hit = wsum > 0
        vol = np.where(hit, vol / np.where(hit, wsum, 1.0), 0.0)
        acc = np.minimum(np.rint(wsum * ACC_UNIT), ACC_MAX).astype(np.int64)
    out_dtype = frames.dtype if integer else np.float32
    volume = vol.reshape(grid.zyx_shape).astype(out_dtype)
    accumulation = np.minimum(acc, ACC_MAX).astype(np.uint16).reshape(grid.zyx_shape)
    if options.fill_holes and options.hole_filling:
        volume = fill_holes(volume, accumulation, options.hole_filling)
    return CompoundedVolume(volume, accumulation, grid)
