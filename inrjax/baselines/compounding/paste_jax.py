"""Freehand compounding in JAX: the float-frame path of :func:`~inrjax.baselines.compounding.paste.compound`.

Same grid, options, pixel mask and PLUS rules as the numpy path (its :func:`plan_paste` is
reused, not copied); the pixels are scattered on the JAX default device by the compiled
program of :mod:`~inrjax.baselines.compounding.splat_jax`. With ``fixed_point`` (PLUS
``Optimization=FULL``) the index transforms are rounded to 18.14 fixed point on the host
(float64) and the per-pixel maths runs in exact int32.

uint8 frames are compounded in float too: MAXIMUM and LATEST are then exactly PLUS's result,
MEAN is the exact mean rounded to the nearest grey level, which is not PLUS's truncating
running integer mean (within one grey level of it in most voxels; see the tests). Hole filling
runs on the host with the numpy :func:`~inrjax.baselines.compounding.hole_filling.fill_holes`.
Volumes are ``[nz, ny, nx]`` as in the numpy path.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from inrjax.baselines.compounding.fixed_point import FIXED_ONE
from inrjax.baselines.compounding.hole_filling import fill_holes
from inrjax.baselines.compounding.options import CompoundingOptions
from inrjax.baselines.compounding.paste import CompoundedVolume, plan_paste
from inrjax.baselines.compounding.splat_jax import INT32_MAX, SplatSpec, make_splat_cached
from inrjax.grid import Grid


def index_transforms(W_T_I: np.ndarray, grid: Grid, fixed_point: bool) -> np.ndarray:
    """``[N, 3, 4]`` pixel ``(x, y, 0, 1)`` -> continuous voxel index, rows x, y, z.

    ``fixed_point``: int32 multiples of 2^-14 (PLUS ``fixed(double)``, round half even, computed
    in float64 as the numpy module does); else float32.
    """
    M = np.einsum("ij,njk->nik", grid.index_T_world(), np.asarray(W_T_I, np.float64))[:, :3]
    if not fixed_point:
        return M.astype(np.float32)
    Mi = np.rint(M * FIXED_ONE)
    if np.abs(Mi).max(initial=0) > INT32_MAX:
        raise ValueError("compound_jax: transform out of the int32 fixed-point range (frames far from the grid?)")
    return Mi.astype(np.int32)


def _check_fixed_range(Mi: np.ndarray, image_shape: tuple[int, int]) -> None:
    """int32 fixed-point positions must not overflow: ``|t| + (H-1)|m_y| + (W-1)|m_x| < 2^31``."""
    h, w = image_shape
    bound = np.abs(Mi[..., 3].astype(np.int64)) + (h - 1) * np.abs(Mi[..., 1].astype(np.int64))
    bound += (w - 1) * np.abs(Mi[..., 0].astype(np.int64))
    if bound.max(initial=0) > INT32_MAX - FIXED_ONE:  # margin for the +1/2 of rounding
        raise ValueError("compound_jax: pixel positions overflow int32 fixed point (frames far from the grid?)")


def compound_jax(
    frames: np.ndarray,
    W_T_I: np.ndarray,
    valid: np.ndarray | None = None,
    options: CompoundingOptions = CompoundingOptions(),
    grid: Grid | None = None,
    *,
    frames_per_chunk: int | None = None,
) -> CompoundedVolume:
    """Reconstruct a volume from tracked frames on the JAX default device.

    Same arguments and result as :func:`~inrjax.baselines.compounding.paste.compound` on float frames.

    Args:
      frames: ``[N, H, W]`` float (or uint8: see the module note on MEAN); may be a device array.
      W_T_I: ``[N, 4, 4]`` image pixel ``(x, y, 0, 1)`` -> world mm.
      valid: ``[N]`` bool; invalid frames are skipped (default: all valid).
      options: reconstruction settings; ``fill_holes`` runs on the host.
      grid: output grid; default
        :func:`~inrjax.baselines.compounding.output_grid.auto_grid`.
      frames_per_chunk: frames per ``lax.scan`` step (device memory vs. step count); default
        1 on the CPU (fastest there: one frame's splats stay in cache), 8 on accelerators.
    Returns:
      :class:`CompoundedVolume`: volume ``[nz, ny, nx]`` float32 for float frames, else the
      frames' integer dtype (MEAN rounded half up, clipped to its range); accumulation uint16.
    """
    n_frames, h, w = frames.shape
    W_T_I, use, grid, xs, ys = plan_paste(frames.shape, W_T_I, valid, options, grid)
    M = index_transforms(W_T_I, grid, options.fixed_point)
    if options.fixed_point:
        _check_fixed_range(M, (h, w))
    if frames_per_chunk is None:
        frames_per_chunk = 1 if jax.default_backend() == "cpu" else 8
    spec = SplatSpec(
        grid_shape=tuple(int(v) for v in grid.shape),
        image_shape=(int(h), int(w)),
        interpolation=options.interpolation,
        compounding=options.compounding,
        fixed_point=bool(options.fixed_point),
        frames_per_chunk=max(1, min(int(frames_per_chunk), n_frames)),
    )
    thr = -np.inf if options.pixel_rejection_threshold is None else float(options.pixel_rejection_threshold)
    vol, acc = make_splat_cached(spec)(
        frames, jnp.asarray(M), jnp.asarray(use), jnp.asarray(xs, jnp.int32), jnp.asarray(ys, jnp.int32), thr
    )
    vol = np.asarray(vol).reshape(grid.zyx_shape)
    accumulation = np.asarray(acc).astype(np.uint16).reshape(grid.zyx_shape)
    dtype = np.dtype(frames.dtype)
    if np.issubdtype(dtype, np.integer):
        info = np.iinfo(dtype)
        if options.compounding == "MEAN":
            vol = np.floor(vol.astype(np.float64) + 0.5)  # nearest grey level, ties up
        volume = np.clip(vol, info.min, info.max).astype(dtype)
    else:
        volume = vol.astype(np.float32)
    if options.fill_holes and options.hole_filling:
        volume = fill_holes(volume, accumulation, options.hole_filling)
    return CompoundedVolume(volume, accumulation, grid)
