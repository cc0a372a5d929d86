"""Compounding inrjax data rather than raw PLUS frames: label masks, and a :class:`~inrjax.types.Sweep`."""

from __future__ import annotations

from typing import Any

import numpy as np

from inrjax.baselines.compounding.options import CompoundingOptions
from inrjax.baselines.compounding.output_grid import auto_grid
from inrjax.baselines.compounding.paste import CompoundedVolume, compound
from inrjax.grid import Grid


def compound_labels(
    labels: np.ndarray,
    W_T_I: np.ndarray,
    valid: np.ndarray | None = None,
    options: CompoundingOptions = CompoundingOptions(),
    grid: Grid | None = None,
    num_classes: int = 2,
) -> tuple[np.ndarray, Grid]:
    """Label volume ``[nz, ny, nx]`` int32 from label masks ``[N, H, W]`` (0 = background).

    Each class c >= 1 is compounded as a 0/255 indicator with ``options`` (so MEAN gives the
    class frequency, MAXIMUM the union); background scores 255 minus the class scores, and
    every voxel takes the best-scoring class (0 where nothing was pasted).
    """
    labels = np.asarray(labels)
    W_T_I = np.asarray(W_T_I, np.float64)
    valid = np.ones(labels.shape[0], bool) if valid is None else np.asarray(valid, bool)
    grid = grid or auto_grid(W_T_I, valid, labels.shape[1:], options)
    scores = []
    for c in range(1, num_classes):
        ind = np.where(labels == c, 255, 0).astype(np.uint8)
        scores.append(compound(ind, W_T_I, valid, options, grid).volume.astype(np.float64))
    cls = np.stack(scores)
    bg = 255.0 - cls.sum(axis=0)
    lab = np.where(cls.max(axis=0) > bg, cls.argmax(axis=0) + 1, 0)
    return lab.astype(np.int32), grid


def compound_sweep(sweep: Any, options: CompoundingOptions, grid: Grid | None = None) -> CompoundedVolume:
    """Compound a :class:`~inrjax.types.Sweep`: float frames in [0, 1] go back to uint8 grey
    levels (``metadata['intensity_scale']``, default 255) so PLUS's integer rules apply."""
    scale = float(sweep.metadata.get("intensity_scale", 255.0))
    frames = np.clip(np.rint(np.asarray(sweep.frames, np.float64) * scale), 0, 255).astype(np.uint8)
    return compound(frames, sweep.W_T_I, sweep.valid, options, grid)
