"""Which voxels of a grid the sweep actually imaged.

An INR answers everywhere, but outside the imaged region its answer is
extrapolation (out-of-fan corners, beyond the sweep's ends). The coverage mask
marks voxels hit by a training pixel, closed across the gaps between frames.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from inrjax.grid import Grid


def coverage_mask(W_T_I: np.ndarray, pixel_mask: np.ndarray, grid: Grid, gap_mm: float | None = None,
                  frames_per_chunk: int = 16) -> np.ndarray:
    """``[X, Y, Z]`` bool: voxels within the imaged region of the frames.

    Args:
      W_T_I: ``[N, 4, 4]`` pixel -> world mm of the frames.
      pixel_mask: ``[H, W]`` bool, pixels that carry data (the fan).
      grid: the voxel grid.
      gap_mm: largest gap to close between neighbouring frames; default the largest
        distance between consecutive frame origins (plus one voxel).
    """
    v, u = np.nonzero(pixel_mask)
    uv1 = np.stack([u, v, np.zeros_like(u), np.ones_like(u)], -1).astype(np.float64)
    hit = np.zeros(grid.shape, bool)
    origin, spacing, shape = np.asarray(grid.origin_mm), np.asarray(grid.spacing_mm), np.asarray(grid.shape)
    for start in range(0, len(W_T_I), frames_per_chunk):
        pts = np.einsum("nij,kj->nki", W_T_I[start : start + frames_per_chunk], uv1)[..., :3].reshape(-1, 3)
        ijk = np.rint((pts - origin) / spacing).astype(np.int64)
        ok = ((ijk >= 0) & (ijk < shape)).all(1)
        hit[tuple(ijk[ok].T)] = True
    if gap_mm is None:
        steps = np.linalg.norm(np.diff(W_T_I[:, :3, 3], axis=0), axis=1) if len(W_T_I) > 1 else np.zeros(1)
        gap_mm = float(steps.max()) + float(spacing.max())
    radius = np.maximum(np.ceil(0.5 * gap_mm / spacing).astype(int), 1)
    structure = np.ones(tuple(2 * radius + 1), bool)
    closed = ndimage.binary_closing(np.pad(hit, radius[:, None].repeat(2, 1)), structure=structure)
    closed = closed[tuple(slice(r, -r) for r in radius)]
    return ndimage.binary_fill_holes(closed)
