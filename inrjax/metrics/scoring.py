"""The ``metrics`` stage: mesh each method's probability volume and score it against the truth.

:class:`MetricsConfig` is the ``metrics`` config group's schema. Nothing here writes files: the
meshes come back to the caller, which writes them (:mod:`inrjax.io.writers`).
"""

from __future__ import annotations

import dataclasses
import logging
from typing import Any

import numpy as np

from inrjax import settings
from inrjax.mesh.extract import MeshConfig, extract_mesh
from inrjax.metrics.agreement import MIN_AGREEMENT_DICE, seed_agreement_dice
from inrjax.metrics.diameter import diameter_error
from inrjax.metrics.roughness import roughness
from inrjax.metrics.seeds import seed_summary
from inrjax.metrics.surface import accuracy
from inrjax.sampling.grid import Grid
from inrjax.types import Mesh

log = logging.getLogger(__name__)

# Under this share of the surface in the kept component a mesh is reported split: specks of a
# trained field cost a few per cent; V2's compounding on the 2026-12-15 H200 sweep, cut by an
# empty voxel plane, kept 56 %.
SPLIT_WARN_FRACTION = 0.8


@dataclasses.dataclass(frozen=True)
class MetricsConfig:
    """Scoring against the ground truth.

    Attributes:
      n_samples: surface points sampled for ASSD / HD95.
      dice_spacing_mm: voxel size of the Dice voxelisation, mm.
      roughness_end_margin_mm: Laplacian roughness of the wall: vertices within this distance
        of the sweep's two ends (the caps) are left out, mm.
    """

    n_samples: int = 20000
    dice_spacing_mm: float = 1.0
    roughness_end_margin_mm: float = 2.0

    def __post_init__(self):
        settings.integer_at_least("metrics.n_samples", self.n_samples, 1)
        settings.positive("metrics.dice_spacing_mm", self.dice_spacing_mm)
        settings.at_least("metrics.roughness_end_margin_mm", self.roughness_end_margin_mm, 0.0)


def score(cfg: MetricsConfig, mesh: Mesh, truth_mesh: Mesh | None, truth_diameter_mm: float | None) -> dict[str, Any]:
    """Roughness (paper Table I) and, with a truth, ASSD/HD95/Dice/volume change/diameter error.

    ``truth_diameter_mm`` is the true maximum diameter *within the imaged region* (measured
    on ``truth_mesh`` the same way), so a sweep that stops short of the aneurysm is not
    scored against a diameter it never saw.
    """
    out = dict(roughness(mesh, reference=truth_mesh, end_axis=1, end_margin_mm=cfg.roughness_end_margin_mm))
    if truth_mesh is not None:
        out.update(accuracy(mesh, truth_mesh, n_samples=cfg.n_samples, dice_spacing_mm=cfg.dice_spacing_mm))
    if truth_diameter_mm is not None:
        try:
            out.update(diameter_error(mesh, truth_diameter_mm))
        except ValueError as e:
            out["diameter_error"] = str(e)
    return {k: v for k, v in out.items() if np.isscalar(v) or isinstance(v, str)}


def mesh_and_score(mesh_cfg: MeshConfig, cfg: MetricsConfig, name: str, prob: np.ndarray, grid: Grid,
                   truth_mesh: Mesh | None, truth_diameter: float | None,
                   method: str | None = None) -> tuple[Mesh | None, dict[str, Any]]:
    """Mesh one method's ``[X, Y, Z]`` probability volume and score it: ``(mesh or None, scores)``.
    A failed reconstruction gives ``(None, {"mesh_error": ...})``, so it cannot take a whole
    multirun grid down."""
    method = method or mesh_cfg.method
    try:
        mesh, info = extract_mesh(mesh_cfg, prob, grid, method=method)
    except ValueError as e:
        log.warning("%s: %s", name, e)
        return None, {"mesh_error": str(e)}
    kept = info["kept_face_fraction"]  # every mesher ends in finish_mesh, which reports it
    if kept < SPLIT_WARN_FRACTION:
        log.warning("%s: the surface is split into %d pieces and the mesh keeps the largest, %.0f %% of it "
                    "(a gap between frames the volume did not bridge, or a lost vessel)",
                    name, info["n_components"], 100 * kept)
    extra = {"hull_excess_mm": info["hull_excess_mm"]} if "hull_excess_mm" in info else {}
    return mesh, {"mesh_method": method, "watertight": bool(info.get("watertight", False)),
                  "mesh_vertices": len(mesh.vertices), "mesh_kept_fraction": kept, **extra,
                  **score(cfg, mesh, truth_mesh, truth_diameter)}


def score_methods(mesh_cfg: MeshConfig, cfg: MetricsConfig, grid: Grid, inr_probs: list[np.ndarray],
                  compounded: np.ndarray | None, truth_mesh: Mesh | None, truth_diameter: float | None,
                  compounding_mesh_method: str | None = None) -> tuple[dict[str, Any], dict[str, Mesh]]:
    """Mesh and score every method: ``({"methods": {"inr": ..., "compounding": ...}, "inr_seeds": [...]},
    {stem: mesh})`` with the stems ``mesh`` (seed 0), ``mesh_ensemble``, ``mesh_compounding``.

    ``inr_probs`` holds one ``[X, Y, Z]`` label probability per seed (the INR row is their mean).
    With several seeds, ``inr_ensemble`` is the mesh of their mean probability: the seeds are
    fitted anyway, and averaging them removes the bumps and local widenings that differ from seed
    to seed; ``seed_agreement_dice`` (per seed) and ``seed_agreement_min`` say how well each seed
    agrees with their mean, with no truth needed.
    """
    meshes: dict[str, Mesh] = {}

    def one(stem: str | None, prob: np.ndarray, method: str | None = None) -> dict[str, Any]:
        mesh, scores = mesh_and_score(mesh_cfg, cfg, stem or "inr seed", prob, grid, truth_mesh, truth_diameter,
                                      method)
        if stem and mesh is not None:
            meshes[stem] = mesh
        return scores

    inr_seeds = [one("mesh" if i == 0 else None, fg) for i, fg in enumerate(inr_probs)]
    result: dict[str, Any] = {"methods": {"inr": seed_summary(inr_seeds)}}
    if len(inr_seeds) > 1:
        result["inr_seeds"] = inr_seeds
        mean_prob = np.mean(inr_probs, axis=0)
        agree = seed_agreement_dice(inr_probs, mean_prob=mean_prob)
        result.update(seed_agreement_dice=agree.tolist(), seed_agreement_min=float(agree.min()))
        for i in np.flatnonzero(agree < MIN_AGREEMENT_DICE):
            log.warning("seed %d disagrees with the others: Dice %.3f with the seeds' mean (under %.2f); "
                        "its mesh may have lost part of the vessel", i, agree[i], MIN_AGREEMENT_DICE)
        result["methods"]["inr_ensemble"] = one("mesh_ensemble", mean_prob)
    if compounded is not None:
        result["methods"]["compounding"] = one("mesh_compounding", compounded, compounding_mesh_method)
    return result, meshes
