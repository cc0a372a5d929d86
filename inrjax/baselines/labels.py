"""The baseline of the ``baseline`` stage: conventional compounding of the training frames' masks
("no INR"), onto the INR's sampling grid.

:class:`BaselineConfig` is the ``baseline`` config group's schema.
"""

from __future__ import annotations

import dataclasses
import logging

import numpy as np
from scipy import ndimage

from inrjax import settings
from inrjax.baselines import compounding as comp
from inrjax.data import calibration
from inrjax.grid import Grid
from inrjax.types import Sweep

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class BaselineConfig:
    """Conventional compounding of the same training frames' label masks ("no INR" column).

    Attributes:
      enabled: compound and score the baseline at all.
      interpolation, compounding, fill_holes: PLUS's ``Interpolation``, ``CompoundingMode`` and
        hole filling (:mod:`inrjax.baselines.compounding`).
      mesh_method: how its volume is meshed (``cubes``, ``paper``); ``None``: as ``mesh.method``.
      coarsen_to_pixels: on a sampling grid finer than half the frames' pixels, compound on a
        coarser multiple of it and interpolate onto it (else the baseline breaks into pieces).
    """

    enabled: bool = True
    interpolation: str = "LINEAR"
    compounding: str = "MEAN"
    fill_holes: bool = True
    mesh_method: str | None = None
    coarsen_to_pixels: bool = True

    def __post_init__(self):
        if self.mesh_method is not None:
            settings.one_of("baseline.mesh_method", self.mesh_method, ("cubes", "paper"))


def compounding_factors(grid_spacing_mm, pixel_mm: float) -> tuple[int, int, int]:
    """Per-axis integer factors ``k`` so that ``k * spacing >= pixel / 2``: the coarsest
    multiple of the sampling grid that is still no coarser than needed (1 where the grid is
    already at least half a pixel)."""
    return tuple(max(1, int(np.ceil(pixel_mm / (2.0 * s) - 1e-9))) for s in grid_spacing_mm)


def compounded_probability(cfg: BaselineConfig, sweep: Sweep, labels: np.ndarray, train_mask: np.ndarray,
                           grid: Grid) -> np.ndarray:
    """The training frames' aorta masks compounded into ``grid`` -> ``[X, Y, Z]`` in [0, 1].

    Each frame pastes its pixels into the nearest voxels, so on a grid much finer than the pixels
    most voxels stay empty and hole filling cannot close the gaps (V1, 1.35 mm pixels: fine at
    1 mm, volume -77 % at 0.5 mm). With ``coarsen_to_pixels`` the masks are compounded on
    the coarsest integer multiple of ``grid`` that is no coarser than half a pixel (what a PLUS
    user sets as output spacing) and the volume is interpolated trilinearly onto ``grid``.
    """
    pixel = max(calibration.pixel_spacing_mm(sweep.geometry))
    factors = (compounding_factors(grid.spacing_mm, pixel) if cfg.coarsen_to_pixels else (1, 1, 1))
    spacing = tuple(float(s * k) for s, k in zip(grid.spacing_mm, factors))
    shape = tuple(int(np.ceil((n - 1) / k)) + 1 for n, k in zip(grid.shape, factors))
    finest = float(min(spacing))
    opts = comp.CompoundingOptions(
        output_spacing=spacing, interpolation=cfg.interpolation,
        compounding=cfg.compounding, fill_holes=cfg.fill_holes,
        hole_filling=(comp.HoleFillingElement.gaussian_mm(finest),) if cfg.fill_holes else (),
        fixed_point=False,
    )
    if pixel > 2.0 * finest:
        log.warning("compounding on a %.3g mm grid, under half the frames' %.3g mm pixels: expect holes "
                    "between frames and a fragmented baseline mesh (baseline.coarsen_to_pixels=true "
                    "avoids it)", finest, pixel)
    cgrid = Grid(origin_mm=tuple(grid.origin_mm), spacing_mm=spacing, shape=shape)
    fan = calibration.data_mask(sweep)
    masks = np.where(fan, (labels > 0).astype(np.float32), 0.0)
    res = comp.compound(masks, sweep.W_T_I, train_mask, opts, cgrid)
    volume = cgrid.xyz_from_zyx(np.asarray(res.volume, np.float32))
    if factors == (1, 1, 1):
        return volume
    # Both grids share voxel (0, 0, 0); fine voxel i sits at coarse index i / k.
    coords = np.meshgrid(*(np.arange(n) / k for n, k in zip(grid.shape, factors)), indexing="ij")
    return ndimage.map_coordinates(volume, coords, order=1, mode="nearest").astype(np.float32)
