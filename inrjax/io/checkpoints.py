"""Fit checkpoints with orbax: atomic saves, digests that detect damage, fallback past a damaged
latest one, and a refusal to resume a run whose configuration differs.

Layout of a checkpoint directory::

    fingerprint.json       the configuration the checkpoints belong to
    <step>/state/          the FitState pytree (orbax StandardSave)
    <step>/history/        per-chunk metrics so far (orbax JsonSave)
    <step>/digest.json     sha256 of every file of the step and of every state array
    corrupt-<step>-<n>/    a step found damaged on restore, moved aside (orbax no longer lists it)

Orbax writes each step into a temporary directory and renames it when complete, so a run killed
mid-save leaves the previous checkpoints intact. ``digest.json`` is written (atomically) right
after; a step without one was cut off before it and counts as damaged.

Why two digests: the file digest is checked before orbax parses anything, covers ``history`` and
orbax's metadata, and names the damaged file; any flipped byte fails it, whether or not orbax's
decoder would notice. The array digest is taken from the in-memory state before saving and checked
on the restored arrays, so it is end to end: it also catches bytes that were wrong before the files
were hashed (write path, page cache) or decoded wrongly, independently of orbax's file layout.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import warnings
from pathlib import Path
from typing import Any

import jax
import numpy as np
import orbax.checkpoint as ocp

from inrjax.io.atomic import write_text

# Orbax logs every save at INFO through absl; keep run logs readable.
logging.getLogger("absl").setLevel(logging.WARNING)

DIGEST = "digest.json"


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


def file_digests(step_dir: Path) -> dict[str, str]:
    """Returns ``{relative path: sha256}`` of every file under ``step_dir`` but the digest itself."""
    out = {}
    for f in sorted(step_dir.rglob("*")):
        rel = f.relative_to(step_dir).as_posix()
        if f.is_file() and rel != DIGEST:
            out[rel] = hashlib.sha256(f.read_bytes()).hexdigest()
    return out


def array_digests(tree: Any) -> dict[str, str]:
    """Returns ``{leaf path: sha256 of dtype, shape and bytes}`` of every leaf of ``tree``."""
    out = {}
    for path, leaf in jax.tree_util.tree_leaves_with_path(tree):
        a = np.ascontiguousarray(np.asarray(jax.device_get(leaf)))
        h = hashlib.sha256(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
        out[jax.tree_util.keystr(path)] = h.hexdigest()
    return out


def _first_mismatch(kind: str, want: dict[str, str], got: dict[str, str]) -> str | None:
    """Returns a description of the first entry of ``want`` that ``got`` lacks or differs in."""
    for name, h in want.items():
        if name not in got:
            return f"{kind} {name} is missing"
        if got[name] != h:
            return f"{kind} {name} does not match its digest"
    return None


class CheckpointStore:
    """Save/restore :class:`~inrjax.inr.train.FitState` pytrees by chunk index (the store
    :func:`inrjax.inr.loop.run_fit` takes: :class:`inrjax.inr.loop.Checkpoints`).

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
        """Returns the steps orbax lists (damaged ones not yet moved aside included), ascending."""
        return sorted(self.manager.all_steps())

    def last_step(self) -> int | None:
        """Returns the newest step orbax lists, or None."""
        steps = self.all_steps()
        return steps[-1] if steps else None

    def step_dir(self, step: int) -> Path:
        # Orbax's default naming: no prefix, no zero padding.
        return self.directory / str(step)

    def save(self, step: int, state: Any, history: list[dict[str, float]]) -> bool:
        """Save ``state`` and ``history`` as ``step``, then its digest.

        Returns False when orbax skipped the save (a step >= ``step`` exists); nothing is written then.
        """
        arrays = array_digests(state)
        saved = self.manager.save(
            step,
            args=ocp.args.Composite(state=ocp.args.StandardSave(state), history=ocp.args.JsonSave(history)),
        )
        self.manager.wait_until_finished()
        if not saved:
            return False
        step_dir = self.step_dir(step)
        digest = {"files": file_digests(step_dir), "arrays": arrays}
        write_text(step_dir / DIGEST, json.dumps(digest, indent=1))
        return True

    def _digest(self, step: int) -> dict | str:
        """Returns the step's stored digest, or a description of why there is none."""
        try:
            digest = json.loads((self.step_dir(step) / DIGEST).read_text())
            if isinstance(digest.get("files"), dict) and isinstance(digest.get("arrays"), dict):
                return digest
        except (OSError, ValueError, AttributeError):
            pass
        return f"{DIGEST} is missing or unreadable, so the step is unverified"

    def check(self, step: int) -> str | None:
        """Read-only check of ``step``'s files against its digest (arrays are checked on restore).

        Returns None when they match, else what is wrong (naming the file). A step without a digest
        (cut off between orbax's rename and the digest write) counts as damaged.
        """
        digest = self._digest(step)
        if isinstance(digest, str):
            return digest
        return _first_mismatch("file", digest["files"], file_digests(self.step_dir(step)))

    def _move_aside(self, step: int) -> Path:
        """Rename a damaged step out of orbax's numeric naming; returns where it went."""
        n = 0
        while (aside := self.directory / f"corrupt-{step}-{n}").exists():
            n += 1
        os.replace(self.step_dir(step), aside)
        self.manager.reload()  # forget the step, so a later save of that number writes
        return aside

    def restore_latest(self, like: Any) -> tuple[int, Any, list[dict[str, float]]] | None:
        """Restore the newest undamaged checkpoint into the structure of ``like``.

        Returns ``(step, state, history)`` or None when there is none. A step is damaged when its
        files or restored arrays do not match its digest, when it has no digest (treated as
        unverified, so damaged), or when orbax fails to restore it. A damaged step is moved aside to
        ``corrupt-<step>-<n>/`` with a warning naming the step and the file or array, and the
        previous one is tried.
        """
        for step in reversed(self.all_steps()):
            problem = self.check(step)
            if problem is None:
                try:
                    restored = self.manager.restore(
                        step,
                        args=ocp.args.Composite(
                            state=ocp.args.StandardRestore(like), history=ocp.args.JsonRestore()
                        ),
                    )
                    problem = _first_mismatch("array", self._digest(step)["arrays"],
                                              array_digests(restored["state"]))
                except Exception as e:  # orbax raises many kinds on damaged files
                    problem = f"orbax failed: {type(e).__name__}: {str(e)[:200]}"
                if problem is None:
                    self.restored_step = step
                    return step, restored["state"], list(restored["history"])
            aside = self._move_aside(step)
            warnings.warn(f"checkpoint step {step} in {self.directory} is corrupt ({problem}); "
                          f"moved it aside to {aside.name}/ and falling back to the previous one",
                          stacklevel=2)
        return None

    def close(self) -> None:
        self.manager.close()
