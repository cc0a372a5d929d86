"""PLUS's integer arithmetic: 18.14 fixed point, accumulation units and its fast floor.

With ``Optimization=FULL`` PLUS evaluates pixel -> voxel positions in 18.14 fixed point:
every matrix element is rounded to a multiple of 2^-14 and the products are then exact
integer maths. The accumulation buffer counts pasted pixels in units of 1/256 (uint16).
"""

from __future__ import annotations

import numpy as np

FIXED_BITS = 14  # PLUS's `fixed` type: 14 fractional bits
FIXED_ONE = 1 << FIXED_BITS
FIXED_HALF = 1 << (FIXED_BITS - 1)
ACC_UNIT = 256  # PLUS ACCUMULATION_MULTIPLIER: one whole pixel in the accumulation buffer
ACC_MAX = 65535  # PLUS ACCUMULATION_MAXIMUM (uint16)
ACC_THRESHOLD = 65279  # PLUS ACCUMULATION_THRESHOLD = ACC_MAX - ACC_UNIT
# PLUS's fast floor/round (from vtkImageReslice) add 2^-17 so values a hair below an
# integer round up; only matters for the float64 (non-FULL) path.
PLUS_FLOOR_TOL = 7.62939453125e-06
MIN_CORNER_WEIGHT = 0.125  # PLUS: MAXIMUM/LATEST splat only to corners with weight >= 1/8


def plus_floor(x: np.ndarray) -> np.ndarray:
    """PLUS's fast floor of float64 ``x``: ``floor(x + 2^-17)`` as int64."""
    return np.floor(np.asarray(x, np.float64) + PLUS_FLOOR_TOL).astype(np.int64)
