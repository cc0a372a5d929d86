"""What a run folder holds, read for the report: every file optional, each missing or unreadable one named.

A report is built from the run's files alone (``metrics.json``, ``config.json``, ``history.json``,
``selection.npz``, ``fields.npz``, the meshes), so an old or partly written run still gets one.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

MESHES = {"truth": "truth_mesh.ply", "inr": "mesh.ply", "compounding": "mesh_compounding.ply"}


@dataclasses.dataclass
class RunFiles:
    """One run's files, read. Every attribute is None (or empty) where its file is missing or unreadable.

    Attributes:
      path: the run folder.
      metrics, config: ``metrics.json``, ``config.json``.
      history: ``history.json``, one dict per chunk.
      selection: ``selection.npz`` arrays (timestamps, trajectory ``[N, 3]`` mm, force ``[N]`` N, train_mask).
      fields: ``fields.npz`` arrays (``inr [S, X, Y, Z]``, ``compounding``, ``truth``, ``intensity``,
        ``coverage``, ``origin_mm``, ``spacing_mm``).
      meshes: ``{"truth" | "inr" | "compounding": trimesh.Trimesh}`` of those present.
      missing: one line per file that is missing or could not be read, saying which and why.
    """

    path: Path
    metrics: dict[str, Any] | None = None
    config: dict[str, Any] | None = None
    history: list[dict[str, Any]] | None = None
    selection: dict[str, np.ndarray] | None = None
    fields: dict[str, np.ndarray] | None = None
    meshes: dict[str, Any] = dataclasses.field(default_factory=dict)
    missing: list[str] = dataclasses.field(default_factory=list)

    @property
    def name(self) -> str:
        return self.path.name


def _json(path: Path, missing: list[str]) -> Any:
    if not path.exists():
        missing.append(f"{path.name}: missing")
        return None
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as e:
        missing.append(f"{path.name}: unreadable ({type(e).__name__}: {e})")
        return None


def _npz(path: Path, missing: list[str]) -> dict[str, np.ndarray] | None:
    if not path.exists():
        missing.append(f"{path.name}: missing")
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except Exception as e:  # a damaged zip member raises zlib or zipfile errors
        missing.append(f"{path.name}: unreadable ({type(e).__name__}: {e})")
        return None


def read_run(path: str | Path) -> RunFiles:
    """Read what exists of the run folder ``path``; never raises for a missing or damaged file."""
    import trimesh

    path = Path(path)
    run = RunFiles(path)
    m = run.missing
    run.metrics = _json(path / "metrics.json", m)
    run.config = _json(path / "config.json", m)
    run.history = _json(path / "history.json", m)
    run.selection = _npz(path / "selection.npz", m)
    run.fields = _npz(path / "fields.npz", m)
    for key, name in MESHES.items():
        f = path / name
        if not f.exists():
            if (run.metrics or {}).get("mesh_skipped"):
                continue  # no masks, so no mesh: the metrics table says so
            if key != "truth" or (run.metrics or {}).get("truth_max_diameter_mm") is not None:
                m.append(f"{name}: missing")
            continue
        try:
            tm = trimesh.load(f, force="mesh", process=False)
            if len(tm.faces):
                run.meshes[key] = tm
            else:
                m.append(f"{name}: has no faces")
        except Exception as e:
            m.append(f"{name}: unreadable ({type(e).__name__}: {e})")
    return run
