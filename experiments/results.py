"""Read finished runs: ``metrics.json``, ``config.json`` and Hydra's ``overrides.yaml`` per job.

A *run* is one job's output directory (``outputs/...`` or one ``multirun/.../<n>``). Every
function here reads files only, never re-runs anything, so tables and figures can be rebuilt
from a copied results tree (e.g. one fetched back from the GPU machine).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import yaml

from inrjax.app.config import upgrade


@dataclasses.dataclass
class Run:
    """One finished job."""

    path: Path
    metrics: dict[str, Any]
    config: dict[str, Any]
    overrides: list[str]

    @property
    def volunteer(self) -> str:
        return str((self.config.get("volunteer") or {}).get("name", self.config["data"]["kind"]))

    @property
    def scan(self) -> str:
        """``free`` or ``breath_hold`` (simulated sweeps), else the data kind."""
        vol = self.config.get("volunteer") or {}
        return str((vol.get("breathing") or {}).get("mode", self.config["data"]["kind"]))

    @property
    def filter(self) -> str:
        """The breathing mode; ``motion_oracle`` for the motion model with the true ``w``."""
        cfg = upgrade(self.config)  # a config.json of before 2026-12-23 in today's layout
        oracle = (cfg.get("motion") or {}).get("w_from_truth")
        return "motion_oracle" if cfg["breathing"]["mode"] == "motion" and oracle else str(cfg["breathing"]["mode"])

    def method(self, name: str) -> dict[str, Any]:
        return self.metrics.get("methods", {}).get(name, {})

    def override(self, key: str) -> str | None:
        """The value given on the command line (or by the sweeper) for ``key``, if any."""
        for o in self.overrides:
            k, _, v = o.lstrip("+~").partition("=")
            if k == key:
                return v
        return None


def find_runs(*paths: str | Path) -> list[Run]:
    """Every run under ``paths`` (run dirs or trees holding them), ordered by path.

    Raises:
      FileNotFoundError: a path does not exist, or holds no finished run (no ``metrics.json``).
    """
    runs = []
    for p in map(Path, paths):
        if not p.exists():
            raise FileNotFoundError(f"{p}: no such results directory")
        found = sorted({m.parent for m in p.rglob("metrics.json")} | ({p} if (p / "metrics.json").exists() else set()))
        if not found:
            raise FileNotFoundError(f"{p}: holds no finished run (no metrics.json under it)")
        runs += [load_run(d) for d in found]
    return sorted(runs, key=lambda r: (_job_order(r.path), str(r.path)))


def _job_order(path: Path) -> tuple:
    return tuple(int(x) if x.isdigit() else 0 for x in path.parts[-1:])


def load_run(path: str | Path) -> Run:
    """One run directory -> :class:`Run` (``overrides`` empty when Hydra did not write them)."""
    path = Path(path)
    metrics = json.loads((path / "metrics.json").read_text())
    config = json.loads((path / "config.json").read_text())
    ov = path / ".hydra" / "overrides.yaml"
    overrides = list(yaml.safe_load(ov.read_text()) or []) if ov.exists() else []
    return Run(path=path, metrics=metrics, config=config, overrides=overrides)


def table1_order(runs: list[Run]) -> list[Run]:
    """Runs in Table I's column order: by volunteer, breath-hold before free breathing."""
    return sorted(runs, key=lambda r: (r.volunteer, r.scan != "breath_hold"))
