"""The ``mesh`` stage: a label probability volume -> one surface, by the configured mesher.

:class:`MeshConfig` is the ``mesh`` config group's schema.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from inrjax import settings
from inrjax.mesh.volume import LabelVolume
from inrjax.sampling.grid import Grid
from inrjax.types import Mesh

METHODS = ("cubes", "paper")


@dataclasses.dataclass(frozen=True)
class MeshConfig:
    """Surface extraction: ``cubes`` (marching cubes of the label probability) or ``paper``
    (per-slice hull boundary, farthest-point sampling, normals, screened Poisson).

    Attributes:
      level: the probability of the surface.
      fps_k: ``paper``: farthest points sampled from the hull boundary.
      fps_spacing_mm: ``paper``: one point per this squared (mm^2) instead of ``fps_k`` (None: ``fps_k``).
      poisson_depth: ``paper``: octree depth of the screened Poisson reconstruction.
    """

    method: str = "cubes"
    level: float = 0.5
    fps_k: int = 4000
    fps_spacing_mm: float | None = None
    poisson_depth: int = 8

    def __post_init__(self):
        # Checked here, not at meshing time: a bad value would otherwise surface only after the fit.
        settings.one_of("mesh.method", self.method, METHODS)
        settings.open_interval("mesh.level", self.level, 0.0, 1.0)
        if self.fps_spacing_mm is not None:
            settings.positive("mesh.fps_spacing_mm", self.fps_spacing_mm)
        settings.integer_at_least("mesh.fps_k", self.fps_k, 1)
        settings.integer_at_least("mesh.poisson_depth", self.poisson_depth, 1)


def label_volume(prob_xyz: np.ndarray, grid: Grid) -> LabelVolume:
    """``prob_xyz [X, Y, Z]`` on ``grid`` as a :class:`LabelVolume` (the sweep along world y)."""
    return LabelVolume(prob=prob_xyz, origin_mm=np.asarray(grid.origin_mm), spacing_mm=np.asarray(grid.spacing_mm),
                       sweep_axis=1)


def extract_mesh(cfg: MeshConfig, prob_xyz: np.ndarray, grid: Grid, method: str | None = None) -> tuple[Mesh, dict]:
    """Surface of ``prob = cfg.level`` by ``method`` (default ``cfg.method``): ``(mesh, info)``."""
    from inrjax.mesh.cubes import marching_cubes

    vol = label_volume(prob_xyz, grid)
    method = method or cfg.method
    settings.one_of("mesh.method", method, METHODS)
    if method == "cubes":
        return marching_cubes(vol, level=cfg.level)
    from inrjax.mesh.poisson import reconstruct_paper  # pymeshlab: only where Poisson meshes are made

    return reconstruct_paper(vol, level=cfg.level, k=cfg.fps_k, spacing_mm=cfg.fps_spacing_mm, depth=cfg.poisson_depth)
