"""Scoring against the simulator's truth: the true aorta on the sampling grid and its maximum diameter."""

from __future__ import annotations

import logging

import numpy as np

from inrjax.metrics.diameter import max_diameter
from inrjax.sampling.grid import Grid
from inrjax.types import Mesh, Truth

log = logging.getLogger(__name__)


def truth_probability(truth: Truth, grid: Grid, covered: np.ndarray) -> np.ndarray | None:
    """``[X, Y, Z]`` float32: the true aorta as a sub-voxel 'probability' (0.5 on the wall)
    inside the imaged region ``covered``; None without a truth."""
    if truth.sdf is None:
        return None
    centres = grid.voxel_centres(np.arange(grid.num_voxels)).reshape(grid.shape + (3,))
    sd = truth.sdf(centres)
    prob = np.clip(0.5 - sd / (2.0 * min(grid.spacing_mm)), 0.0, 1.0)
    return np.where(covered, prob, 0.0).astype(np.float32)


def truth_max_diameter(truth_mesh: Mesh) -> tuple[float | None, bool]:
    """``(diameter, at_end)``: maximum diameter (mm) of the imaged truth's mesh, ``None``
    (logged) where it is not a tube, and whether it lies at an end of the imaged region
    (logged: the sweep stopped or started on the aneurysm, whose widest part was not imaged)."""
    try:
        md = max_diameter(truth_mesh)
    except ValueError as e:
        log.warning("truth diameter: %s", e)
        return None, False
    if md["at_end"]:
        log.warning("truth diameter: the imaged maximum (%.1f mm) lies at an end of the imaged region; the "
                    "widest part of the aneurysm may lie outside the sweep, and every method's diameter there "
                    "depends on where its mesh is cut (start the sweep earlier or run it longer)",
                    md["max_diameter_mm"])
    return md["max_diameter_mm"], md["at_end"]
