"""Freehand compounding in JAX: the float-frame path of :mod:`inrjax.baselines.compounding`.

Same grid, options, pixel mask and PLUS rules as the numpy module (its :class:`Grid`,
:class:`CompoundingOptions`, :func:`auto_grid`, :func:`pixel_mask` are reused, not copied):

- Pixel -> voxel index ``M = grid.index_T_world() @ W_T_I``. With ``fixed_point`` (PLUS
  ``Optimization=FULL``) ``M`` is rounded to 18.14 fixed point on the host (float64) and the
  per-pixel maths runs in exact int32, so voxel indices and trilinear weights are bit-identical
  to the numpy module; otherwise it runs in the default JAX float (float32 unless x64 is on),
  and a pixel lying within float32 rounding of a voxel boundary may land one voxel over.
- NEAREST_NEIGHBOR: voxel ``round(p)``. LINEAR: trilinear splat to the 8 voxels around ``p``,
  only when all 8 are inside; MAXIMUM / LATEST with LINEAR only touch corners of weight >= 1/8.
- MEAN: exact weighted mean (sums ``w v`` and ``w`` scattered with ``.at[].add``).
  MAXIMUM: ``.at[].max``; the accumulation keeps the weight of the first contribution (frame,
  pixel, corner 7..0 order) that reached the maximum, as the numpy module. LATEST: the last
  contribution in that order wins: per chunk, scatter-max its order key, then every
  contribution whose key survived writes its value (one writer per voxel).
- Frames are processed ``frames_per_chunk`` at a time in a ``lax.scan``, so device memory is
  the frame stack (in its own dtype) + the volume buffers + one chunk's splats
  (about ``frames_per_chunk * 8 corners * H * W * 16`` bytes for LINEAR).

uint8 frames are compounded in float too: MAXIMUM and LATEST are then exactly PLUS's result,
MEAN is the exact mean rounded to the nearest grey level, which is not PLUS's truncating
running integer mean (within one grey level of it in most voxels; see the tests). Hole filling
runs on the host with the numpy :func:`fill_holes`.
Arrays are ``[nz, ny, nx]`` as in the numpy module.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from inrjax.baselines.compounding import (
    ACC_MAX,
    ACC_UNIT,
    FIXED_BITS,
    FIXED_HALF,
    FIXED_ONE,
    MIN_CORNER_WEIGHT,
    PLUS_FLOOR_TOL,
    CompoundedVolume,
    CompoundingOptions,
    Grid,
    auto_grid,
    fill_holes,
    pixel_mask,
)

_INT32_MAX = 2**31 - 1


@dataclasses.dataclass(frozen=True)
class SplatSpec:
    """Static (shape-defining) settings of one compiled splat program.

    Attributes:
      grid_shape: ``(nx, ny, nz)`` voxels.
      image_shape: ``(H, W)`` pixels.
      interpolation, compounding, fixed_point: as :class:`CompoundingOptions`.
      frames_per_chunk: frames scattered per ``lax.scan`` step.
    """

    grid_shape: tuple[int, int, int]
    image_shape: tuple[int, int]
    interpolation: str = "NEAREST_NEIGHBOR"
    compounding: str = "MEAN"
    fixed_point: bool = True
    frames_per_chunk: int = 4


def index_transforms(W_T_I: np.ndarray, grid: Grid, fixed_point: bool) -> np.ndarray:
    """``[N, 3, 4]`` pixel ``(x, y, 0, 1)`` -> continuous voxel index, rows x, y, z.

    ``fixed_point``: int32 multiples of 2^-14 (PLUS ``fixed(double)``, round half even, computed
    in float64 as the numpy module does); else float32.
    """
    M = np.einsum("ij,njk->nik", grid.index_T_world(), np.asarray(W_T_I, np.float64))[:, :3]
    if not fixed_point:
        return M.astype(np.float32)
    Mi = np.rint(M * FIXED_ONE)
    if np.abs(Mi).max(initial=0) > _INT32_MAX:
        raise ValueError("compound_jax: transform out of the int32 fixed-point range (frames far from the grid?)")
    return Mi.astype(np.int32)


def _check_fixed_range(Mi: np.ndarray, image_shape: tuple[int, int]) -> None:
    """int32 fixed-point positions must not overflow: ``|t| + (H-1)|m_y| + (W-1)|m_x| < 2^31``."""
    h, w = image_shape
    bound = np.abs(Mi[..., 3].astype(np.int64)) + (h - 1) * np.abs(Mi[..., 1].astype(np.int64))
    bound += (w - 1) * np.abs(Mi[..., 0].astype(np.int64))
    if bound.max(initial=0) > _INT32_MAX - FIXED_ONE:  # margin for the +1/2 of rounding
        raise ValueError("compound_jax: pixel positions overflow int32 fixed point (frames far from the grid?)")


def _positions(M: jnp.ndarray, px: jnp.ndarray, py: jnp.ndarray) -> jnp.ndarray:
    """``[C, 3, K]`` voxel-index positions of pixels ``(px, py)`` ``[K]`` under ``M [C, 3, 4]``.

    Same association order as the numpy module (exact for int32 fixed point)."""
    return (M[:, :, 3:4] + py[None, None] * M[:, :, 1:2]) + px[None, None] * M[:, :, 0:1]


def _nearest(p: jnp.ndarray, fixed: bool, shape_xyz) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Flat voxel index ``[C, K]`` of ``round(p)`` (ties up) and whether it is inside."""
    if fixed:
        v = jnp.right_shift(p + FIXED_HALF, FIXED_BITS)  # arithmetic shift = floor
    else:
        v = jnp.floor(p + 0.5 + PLUS_FLOOR_TOL).astype(jnp.int32)  # PLUS fast round, see numpy module
    nx, ny, nz = shape_xyz
    n = jnp.array([nx, ny, nz], jnp.int32)[None, :, None]
    inside = ((v >= 0) & (v < n)).all(axis=1)
    idx = (v[:, 2] * ny + v[:, 1]) * nx + v[:, 0]
    return idx, inside


def _corners(p: jnp.ndarray, fixed: bool, shape_xyz) -> tuple[jnp.ndarray, jnp.ndarray, jnp.ndarray]:
    """Trilinear splat of ``p [C, 3, K]``: flat index ``[C, 8, K]``, weight ``[C, 8, K]`` (float,
    exact multiples of 2^-14 when ``fixed``) and all-8-inside ``[C, K]``; corner order
    j = 0..7 as the numpy ``_corner_weights`` (x0y0z0, x0y0z1, x0y1z0, ...)."""
    if fixed:
        lo = jnp.right_shift(p, FIXED_BITS)
        f = p - jnp.left_shift(lo, FIXED_BITS)
        r = FIXED_ONE - f

        def mul(a, b):  # PLUS fixed::fast_multiply; a, b <= 2^14 so a*b fits int32
            return jnp.right_shift(a * b + FIXED_HALF, FIXED_BITS)
    else:
        lo = jnp.floor(p + PLUS_FLOOR_TOL).astype(jnp.int32)  # PLUS fast floor, see numpy module
        f = p - lo
        r = 1.0 - f
        mul = jnp.multiply
    hi = lo + (f != 0).astype(jnp.int32)
    nx, ny, nz = shape_xyz
    n = jnp.array([nx, ny, nz], jnp.int32)[None, :, None]
    inside = ((lo >= 0) & (hi <= n - 1)).all(axis=1)
    rx, ry, rz = r[:, 0], r[:, 1], r[:, 2]
    fx, fy, fz = f[:, 0], f[:, 1], f[:, 2]
    yz = (mul(ry, rz), mul(ry, fz), mul(fy, rz), mul(fy, fz))
    w = jnp.stack([mul(rx, t) for t in yz] + [mul(fx, t) for t in yz], axis=1)
    if fixed:
        w = w.astype(jnp.float32) / FIXED_ONE  # exact: integers < 2^15 scaled by a power of 2
    xs = (lo[:, 0],) * 4 + (hi[:, 0],) * 4
    ys = (lo[:, 1], lo[:, 1], hi[:, 1], hi[:, 1]) * 2
    zs = (lo[:, 2], hi[:, 2]) * 4
    idx = jnp.stack([(z * ny + y) * nx + x for x, y, z in zip(xs, ys, zs)], axis=1)
    return idx, w, inside


def _acc_of_weight(w: jnp.ndarray, fixed: bool) -> jnp.ndarray:
    """Accumulation units (256 = one pixel) of a corner weight, rounded as the numpy module."""
    if fixed:  # (wf * 256 + 2^13) >> 14 on the fixed-point weight = floor(w * 256 + 1/2)
        return jnp.floor(w * ACC_UNIT + 0.5).astype(jnp.int32)
    return jnp.rint(w * ACC_UNIT).astype(jnp.int32)


def make_splat(spec: SplatSpec) -> Callable:
    """A jitted ``splat(frames, M, use, px, py, threshold) -> (volume [V], accumulation [V])``.

    Args of ``splat``:
      frames: ``[N, H, W]`` any real dtype (converted to float32 per chunk).
      M: ``[N, 3, 4]`` from :func:`index_transforms` (int32 fixed point or float).
      use: ``[N]`` bool; False frames contribute nothing.
      px, py: ``[K]`` int32 pixel columns / rows to paste, in raster order (PLUS processing order).
      threshold: scalar float; pixels with value below it are rejected (``-inf``: none).
    Returns:
      flat ``volume`` float32 and ``accumulation`` int32 (256 = one pixel, capped at 65535),
      ``V = nx * ny * nz`` in ``[nz, ny, nx]`` C order.
    """
    nx, ny, nz = spec.grid_shape
    V = nx * ny * nz
    if V >= _INT32_MAX:
        raise ValueError(f"compound_jax: grid of {V} voxels exceeds int32 indexing")
    C = int(spec.frames_per_chunk)
    linear = spec.interpolation == "LINEAR"
    fixed = spec.fixed_point
    mode = spec.compounding
    ncorner = 8 if linear else 1
    h, w = spec.image_shape
    if C * h * w * ncorner >= _INT32_MAX:
        raise ValueError("compound_jax: frames_per_chunk too large for int32 order keys")
    min_w = MIN_CORNER_WEIGHT  # fixed weights are exact multiples of 2^-14, so >= 1/8 is exact

    def contributions(frames, M, use, fidx, px, py, threshold):
        """Flat ``(index [L], value [L], weight [L], order key [L])`` of one chunk; index ``V``
        (out of range, dropped by the scatters) where a contribution does not count."""
        pix = py * w + px
        vals = frames.reshape(frames.shape[0], -1)[fidx[:, None], pix[None, :]].astype(jnp.float32)  # [C, K]
        ok = use[:, None] & (vals >= threshold)
        p = _positions(M, px, py)
        k = jnp.arange(px.shape[0], dtype=jnp.int32)
        frame_key = jnp.arange(C, dtype=jnp.int32)[:, None] * (px.shape[0] * ncorner)  # [C, 1]
        if not linear:
            idx, inside = _nearest(p, fixed, spec.grid_shape)
            ok = ok & inside
            wt = jnp.ones_like(vals)
            key = frame_key + k[None]
            return (jnp.where(ok, idx, V).ravel(), vals.ravel(), wt.ravel(), key.ravel())
        idx, wt, inside = _corners(p, fixed, spec.grid_shape)  # [C, 8, K]
        ok = (ok & inside)[:, None, :]
        if mode in ("MAXIMUM", "LATEST"):
            ok = ok & (wt >= min_w)
        # PLUS order inside a frame: pixel by pixel, corners j = 7 .. 0
        key = frame_key[:, :, None] + k[None, None, :] * 8 + (7 - jnp.arange(8, dtype=jnp.int32))[None, :, None]
        vals = jnp.broadcast_to(vals[:, None, :], idx.shape)
        return (jnp.where(ok, idx, V).ravel(), vals.ravel(), wt.ravel(), key.ravel())

    def gather(buf, idx, fill):
        return buf.at[idx].get(mode="fill", fill_value=fill)

    def step(state, chunk, frames, px, py, threshold):
        M, use, fidx = chunk
        idx, val, wt, key = contributions(frames, M, use, fidx, px, py, threshold)
        if mode == "MEAN":
            (sums,) = state
            return (sums.at[idx].add(jnp.stack([wt * val, wt], axis=-1), mode="drop"),), None
        vol, acc, keybuf = state
        if mode == "MAXIMUM":
            old = gather(vol, idx, 0.0)
            vol = vol.at[idx].max(val, mode="drop")
            if not linear:  # numpy NN MAXIMUM marks every pasted voxel as one pixel
                return (vol, acc.at[idx].set(ACC_UNIT, mode="drop"), keybuf), None
            new = gather(vol, idx, 0.0)
            cand = jnp.where((val == new) & (val > old), idx, V)  # PLUS: strictly larger only
            keybuf = keybuf.at[cand].set(_INT32_MAX, mode="drop").at[cand].min(key, mode="drop")
            win = jnp.where(gather(keybuf, cand, -1) == key, cand, V)  # first in order wins
            return (vol, acc.at[win].set(_acc_of_weight(wt, fixed), mode="drop"), keybuf), None
        # LATEST: the last contribution in processing order wins
        keybuf = keybuf.at[idx].set(-1, mode="drop").at[idx].max(key, mode="drop")
        win = jnp.where(gather(keybuf, idx, -2) == key, idx, V)
        vol = vol.at[win].set(val, mode="drop")
        a = ACC_UNIT if not linear else _acc_of_weight(wt, fixed)
        return (vol, acc.at[win].set(a, mode="drop"), keybuf), None

    @jax.jit
    def splat(frames, M, use, px, py, threshold):
        n = frames.shape[0]
        n_chunks = -(-n // C)
        pad = n_chunks * C - n
        M_p = jnp.concatenate([M, jnp.zeros((pad,) + M.shape[1:], M.dtype)]) if pad else M
        use_p = jnp.concatenate([use, jnp.zeros((pad,), bool)]) if pad else use
        fidx = jnp.minimum(jnp.arange(n_chunks * C, dtype=jnp.int32), n - 1)  # padded frames: masked by use
        xs = (M_p.reshape(n_chunks, C, 3, 4), use_p.reshape(n_chunks, C), fidx.reshape(n_chunks, C))
        threshold = jnp.asarray(threshold, jnp.float32)
        body = functools.partial(step, frames=frames, px=px, py=py, threshold=threshold)
        if mode == "MEAN":
            (sums,), _ = jax.lax.scan(body, (jnp.zeros((V, 2), jnp.float32),), xs)
            wsum = sums[:, 1]
            hit = wsum > 0
            vol = jnp.where(hit, sums[:, 0] / jnp.where(hit, wsum, 1.0), 0.0)
            acc = jnp.minimum(jnp.rint(wsum * ACC_UNIT), ACC_MAX).astype(jnp.int32)
            return vol, acc
        init = (jnp.zeros((V,), jnp.float32), jnp.zeros((V,), jnp.int32), jnp.zeros((V,), jnp.int32))
        (vol, acc, _), _ = jax.lax.scan(body, init, xs)
        return vol, jnp.minimum(acc, ACC_MAX)

    return splat


_make_splat_cached = functools.lru_cache(maxsize=32)(make_splat)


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

    Same arguments and result as :func:`inrjax.baselines.compounding.compound` on float frames.

    Args:
      frames: ``[N, H, W]`` float (or uint8: see the module note on MEAN); may be a device array.
      W_T_I: ``[N, 4, 4]`` image pixel ``(x, y, 0, 1)`` -> world mm.
      valid: ``[N]`` bool; invalid frames are skipped (default: all valid).
      options: reconstruction settings; ``fill_holes`` runs on the host.
      grid: output grid; default :func:`auto_grid`.
      frames_per_chunk: frames per ``lax.scan`` step (device memory vs. step count); default
        1 on the CPU (fastest there: one frame's splats stay in cache), 8 on accelerators.
    Returns:
      :class:`CompoundedVolume`: volume ``[nz, ny, nx]`` float32 for float frames, else the
      frames' integer dtype (MEAN rounded half up, clipped to its range); accumulation uint16.
    """
    n_frames, h, w = frames.shape
    W_T_I = np.asarray(W_T_I, np.float64)
    valid = np.ones(n_frames, bool) if valid is None else np.asarray(valid, bool)
    use = valid & (np.arange(n_frames) % options.skip_interval == 0)
    grid = grid or auto_grid(W_T_I, use, (h, w), options)
    M = index_transforms(W_T_I, grid, options.fixed_point)
    if options.fixed_point:
        _check_fixed_range(M, (h, w))
    ys, xs = np.nonzero(pixel_mask((h, w), options))  # raster order = PLUS processing order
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
    vol, acc = _make_splat_cached(spec)(
        frames, jnp.asarray(M), jnp.asarray(use), jnp.asarray(xs, jnp.int32), jnp.asarray(ys, jnp.int32), thr
    )
    vol = np.asarray(vol).reshape(grid.array_shape)
    accumulation = np.asarray(acc).astype(np.uint16).reshape(grid.array_shape)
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
