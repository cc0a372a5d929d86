"""The run's output files (each written atomically): meshes, volumes, fields, frame selection."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from inrjax.io import volumes
from inrjax.io.atomic import atomic_path, write_npz
from inrjax.sampling.grid import Grid
from inrjax.types import Mesh, Sweep


def write_mesh(stem: Path, mesh: Mesh) -> None:
    """Write ``stem.ply`` and ``stem.stl``."""
    tm = mesh.to_trimesh()
    for ext in ("ply", "stl"):
        with atomic_path(stem.with_suffix(f".{ext}")) as tmp:
            tm.export(tmp, file_type=ext)


def write_volumes(out: Path, grid: Grid, nifti: bool, mha: bool, **arrays: np.ndarray) -> None:
    """Write each ``name=[X, Y, Z]`` array as ``out/name.nii.gz`` and/or ``out/name.mha``."""
    exts = [e for e, on in ((".nii.gz", nifti), (".mha", mha)) if on]
    for name, arr in arrays.items():
        for ext in exts:
            volumes.write_volume(out / f"{name}{ext}", arr, grid.origin_mm, grid.spacing_mm)


def write_fields(path: Path, grid: Grid, inr_probs: list[np.ndarray], compounded: np.ndarray | None,
                 covered: np.ndarray, intensity: np.ndarray | None = None, truth: np.ndarray | None = None) -> None:
    """``fields.npz``: the grid, each seed's INR label probability ``[S, X, Y, Z]``, compounding's
    ``[X, Y, Z]``, the coverage mask (to re-mesh and re-score without fitting again), and for the report
    seed 0's ``intensity`` and the ``truth`` probability ``[X, Y, Z]`` where known."""
    arrays = {"origin_mm": np.asarray(grid.origin_mm), "spacing_mm": np.asarray(grid.spacing_mm),
              "inr": np.stack(inr_probs).astype(np.float32), "coverage": covered.astype(bool)}
    for name, vol in (("compounding", compounded), ("intensity", intensity), ("truth", truth)):
        if vol is not None:
            arrays[name] = np.asarray(vol, np.float32)
    write_npz(path, **arrays)


def write_selection(path: Path, sweep: Sweep, train_mask: np.ndarray, held: np.ndarray,
                    semantic_weight: np.ndarray) -> None:
    """``selection.npz``, which frames trained (for figures): timestamps, trajectory, force, masks, QC weights,
    and each frame's image centre in world mm (``frame_centres_mm [N, 3]``: where the sweep runs)."""
    h, w = sweep.image_shape
    centres = (np.asarray(sweep.W_T_I) @ np.array([(w - 1) / 2.0, (h - 1) / 2.0, 0.0, 1.0]))[:, :3]
    arrays = {"timestamps": sweep.timestamps, "train_mask": train_mask, "holdout_mask": held,
              "semantic_weight": semantic_weight, "frame_centres_mm": centres}
    if sweep.trajectory is not None:
        arrays["trajectory"] = sweep.trajectory
    if sweep.force is not None:
        arrays["force"] = sweep.force
    write_npz(path, **arrays)
