"""Fit checkpoints with orbax: atomic saves, fallback past a corrupt latest one,
and a refusal to resume a run whose configuration differs.

Layout of a checkpoint directory::

    fingerprint.json       the configuration the checkpoints belong to
    <step>/state/          the FitState pytree (orbax StandardSave)
    <step>/history/        per-chunk metrics so far (orbax JsonSave)

Orbax writes each step into a temporary directory and renames it when complete,
so a run killed mid-save leaves the previous checkpoints intact.
"""

from __future__ import annotations

import json
import logging
import os
import warnings
from pathlib import Path
from typing import Any

import orbax.checkpoint as ocp

from inrjax.io.atomic import write_text

# Orbax logs every save at INFO through absl; keep run logs readable.
logging.getLogger("absl").setLevel(logging.WARNING)


class CheckpointMismatchError(RuntimeError):
    """The checkpoint directory belongs to a run with another configuration."""


def _diff(a: dict, b: dict, prefix: str = "") -> list[str]:
    out = []
    for k in sorted(set(a) | set(b)):
        va, vb = a.get(k, "<missing>"), b.get(k, "<missing>")
        if isinstance(va, dict) and isinstance(vb, dict):
            out += _diff(va, vb, f"{prefix}{k}.")
        elif va != vb:
            out.append(f"{prefix}{k}: checkpoint has {va!r}, this run has {vb!r}")
    return out


class CheckpointStore:
    """Save/restore :class:`~inrjax.inr.train.FitState` pytrees by chunk index.

    Args:
      directory: where checkpoints live (created).
      fingerprint: JSON-serialisable description of everything that shapes the fit
        (model, schedule, data identity, seed); resuming under another is refused.
      max_to_keep: how many recent checkpoints to keep (>= 2, so one can fall back).
      every: save after every ``every``-th chunk (and always after the last).
    """

    def __init__(self, directory: str | os.PathLike, fingerprint: dict[str, Any], max_to_keep: int = 3,
                 every: int = 1):
        if every < 1:
            raise ValueError(f"CheckpointStore: every must be >= 1, got {every}")
        self.every = every
        self.directory = Path(directory).absolute()
        self.directory.mkdir(parents=True, exist_ok=True)
        fp = json.loads(json.dumps(fingerprint))  # normalise tuples etc.
        fp_path = self.directory / "fingerprint.json"
        if fp_path.exists():
            old = json.loads(fp_path.read_text())
            if old != fp:
                raise CheckpointMismatchError(
                    f"{self.directory}: refusing to resume with a different configuration:\n  "
                    + "\n  ".join(_diff(old, fp))
                    + "\nUse a new output directory or delete the old checkpoints."
                )
        else:
            write_text(fp_path, json.dumps(fp, indent=2, sort_keys=True))
        self.restored_step: int | None = None  # set by restore_latest: the chunk a run resumed after
        self.manager = ocp.CheckpointManager(
            self.directory,
            options=ocp.CheckpointManagerOptions(
                max_to_keep=max(2, max_to_keep), create=True, enable_async_checkpointing=False
            ),
        )

    def all_steps(self) -> list[int]:
        return sorted(self.manager.all_steps())

    def save(self, step: int, state: Any, history: list[dict[str, float]]) -> None:
        self.manager.save(
            step,
            args=ocp.args.Composite(state=ocp.args.StandardSave(state), history=ocp.args.JsonSave(history)),
        )
        self.manager.wait_until_finished()

    def restore_latest(self, like: Any) -> tuple[int, Any, list[dict[str, float]]] | None:
        """Restore the newest readable checkpoint into the structure of ``like``.

        Returns ``(step, state, history)`` or None when there is none. A checkpoint
        that fails to restore is skipped with a warning and the previous one is tried.
        """
        for step in reversed(self.all_steps()):
            try:
                restored = self.manager.restore(
                    step,
                    args=ocp.args.Composite(
                        state=ocp.args.StandardRestore(like), history=ocp.args.JsonRestore()
                    ),
                )
                self.restored_step = step
                return step, restored["state"], list(restored["history"])
            except Exception as e:  # orbax raises many kinds on damaged files
                warnings.warn(f"checkpoint step {step} in {self.directory} is corrupt "
                              f"({type(e).__name__}: {str(e)[:200]}); falling back to the previous one",
                              stacklevel=2)
        return None

    def close(self) -> None:
        self.manager.close()
