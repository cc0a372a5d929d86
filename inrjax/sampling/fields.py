"""The ``sampling`` stage: each fitted seed's field sampled on the grid over the imaged region.

:class:`SamplingConfig` is the ``sampling`` config group's schema.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from inrjax import settings
from inrjax.sampling.grid import Grid, sample_field


@dataclasses.dataclass(frozen=True)
class SamplingConfig:
    """Dense field sampling.

    Attributes:
      spacing_mm: voxel spacing, mm.
      chunk: points per compiled evaluation.
      supersample: average the field over ``s^3`` points per voxel instead of taking it at the
        centre (1: the centre; :func:`inrjax.sampling.grid.make_evaluator`).
      write_nifti, write_mha: write the volumes as NIfTI / MetaImage.
      write_npz: ``fields.npz``, the label volumes + grid, to re-mesh without re-fitting.
    """

    spacing_mm: float = 1.0
    chunk: int = 65536
    supersample: int = 1
    write_nifti: bool = True
    write_mha: bool = True
    write_npz: bool = True

    def __post_init__(self):
        # Checked here, not at sampling time: a bad value would otherwise surface only after the fit.
        settings.positive("sampling.spacing_mm", self.spacing_mm)
        settings.integer_at_least("sampling.chunk", self.chunk, 1)
        settings.integer_at_least("sampling.supersample", self.supersample, 1)


def sample_seeds(cfg: SamplingConfig, fit_apply, states: list, grid: Grid,
                 covered: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
    """``(seed 0's intensity [X, Y, Z], each seed's foreground probability [X, Y, Z])``, zero
    outside ``covered``; ``states`` are :class:`~inrjax.inr.train.FitState` per seed."""
    intensity0, fgs = None, []
    for i, st in enumerate(states):
        intensity, probs = sample_field(fit_apply, st.kept_params, st.center_mm, st.half_extent_mm, grid,
                                        cfg.chunk, cfg.supersample)
        fgs.append(np.where(covered, 1.0 - probs[..., 0], 0.0).astype(np.float32))
        if i == 0:
            intensity0 = np.where(covered, intensity, 0.0).astype(np.float32)
    return intensity0, fgs
