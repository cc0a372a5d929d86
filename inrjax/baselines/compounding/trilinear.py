"""PLUS's "reverse trilinear" splat: the 8 voxels around a point and their weights (numpy)."""

from __future__ import annotations

import numpy as np

from inrjax.baselines.compounding.fixed_point import FIXED_BITS, FIXED_HALF, FIXED_ONE, plus_floor


def corner_weights(p: np.ndarray, fixed_point: bool, shape_xyz) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Trilinear splat of points ``p [3, K]`` (voxel index units; fixed ints or float).

    Returns ``(flat voxel index [8, K], weight [8, K], inside [K])`` in PLUS's corner order
    (j = 0..7: x0y0z0, x0y0z1, x0y1z0, x0y1z1, x1y0z0, ...); weights are fixed-point ints
    (1.0 = 2^14) or floats.
    """
    if fixed_point:
        lo = p >> FIXED_BITS
        f = p - (lo << FIXED_BITS)
        r = FIXED_ONE - f

        def mul(x, y):  # PLUS fixed::fast_multiply
            return (x * y + FIXED_HALF) >> FIXED_BITS
    else:
        lo = plus_floor(p)
        f = p - lo
        r = 1.0 - f
        mul = np.multiply
    hi = lo + (f != 0)
    n = np.asarray(shape_xyz, np.int64)[:, None]
    inside = ((lo >= 0) & (hi <= n - 1)).all(axis=0)
    rx, ry, rz = r
    fx, fy, fz = f
    yz = (mul(ry, rz), mul(ry, fz), mul(fy, rz), mul(fy, fz))
    w = np.stack([mul(rx, t) for t in yz] + [mul(fx, t) for t in yz])
    nx, ny = int(shape_xyz[0]), int(shape_xyz[1])
    xs = (lo[0], lo[0], lo[0], lo[0], hi[0], hi[0], hi[0], hi[0])
    ys = (lo[1], lo[1], hi[1], hi[1]) * 2
    zs = (lo[2], hi[2]) * 4
    idx = np.stack([(z * ny + y) * nx + x for x, y, z in zip(xs, ys, zs)])
    return idx, w, inside
