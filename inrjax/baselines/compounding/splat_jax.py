"""The compiled splat of the JAX compounding path: frames -> flat volume and accumulation.

One jitted program per :class:`SplatSpec` scatters the pixels of ``frames_per_chunk`` frames
per ``lax.scan`` step, with PLUS's rules (as :mod:`~inrjax.baselines.compounding.paste`):

- Positions come from ``M [N, 3, 4]`` (:func:`~inrjax.baselines.compounding.paste_jax.index_transforms`):
  int32 18.14 fixed point with ``fixed_point``, so voxel indices and trilinear weights are
  bit-identical to the numpy module; otherwise the default JAX float (float32 unless x64 is
  on), where a pixel within float32 rounding of a voxel boundary may land one voxel over.
- NEAREST_NEIGHBOR: voxel ``round(p)``. LINEAR: trilinear splat to the 8 voxels around ``p``,
  only when all 8 are inside; MAXIMUM / LATEST with LINEAR only touch corners of weight >= 1/8.
- MEAN: exact weighted mean (sums ``w v`` and ``w`` scattered with ``.at[].add``).
  MAXIMUM: ``.at[].max``; the accumulation keeps the weight of the first contribution (frame,
  pixel, corner 7..0 order) that reached the maximum, as the numpy module. LATEST: the last
  contribution in that order wins: per chunk, scatter-max its order key, then every
  contribution whose key survived writes its value (one writer per voxel).
- Device memory is the frame stack (in its own dtype) + the volume buffers + one chunk's
  splats (about ``frames_per_chunk * 8 corners * H * W * 16`` bytes for LINEAR).

Flat volumes index ``[nz, ny, nx]`` in C order (:attr:`inrjax.grid.Grid.zyx_shape`).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Callable

import jax
import jax.numpy as jnp

from inrjax.baselines.compounding.fixed_point import (
    ACC_MAX,
    ACC_UNIT,
    FIXED_BITS,
    FIXED_HALF,
    FIXED_ONE,
    MIN_CORNER_WEIGHT,
    PLUS_FLOOR_TOL,
)

INT32_MAX = 2**31 - 1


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
    exact multiples of 2^-14 when ``fixed``) and all-8-inside ``[C, K]``; corner order j = 0..7
    (x0y0z0, x0y0z1, x0y1z0, ...) as :func:`~inrjax.baselines.compounding.trilinear.corner_weights`."""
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
    if V >= INT32_MAX:
        raise ValueError(f"compound_jax: grid of {V} voxels exceeds int32 indexing")
    C = int(spec.frames_per_chunk)
    linear = spec.interpolation == "LINEAR"
    fixed = spec.fixed_point
    mode = spec.compounding
    ncorner = 8 if linear else 1
    h, w = spec.image_shape
    if C * h * w * ncorner >= INT32_MAX:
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
            keybuf = keybuf.at[cand].set(INT32_MAX, mode="drop").at[cand].min(key, mode="drop")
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


make_splat_cached = functools.lru_cache(maxsize=32)(make_splat)
