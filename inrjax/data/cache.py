"""A content-addressed cache of simulated sweeps, so ablation grids simulate each volunteer once.

The key is a SHA-256 of the simulation's inputs (volunteer and robot-loop settings as JSON)
and of the simulator's own source files, so editing ``sim/`` never serves a stale sweep.
Entries are written atomically (:func:`inrjax.data.sweeps.save_sweep`); an unreadable entry
is reported and simulated again.
"""

from __future__ import annotations

import functools
import hashlib
import json
import logging
from pathlib import Path
from typing import Any, Callable

from inrjax.data.sweeps import load_sweep, save_sweep
from inrjax.types import Sweep, SweepError

log = logging.getLogger(__name__)


@functools.lru_cache(maxsize=None)
def source_digest(package_dir: str | Path) -> str:
    """SHA-256 over the ``.py`` files and assets of a package directory (sorted, path + bytes).

    Computed once per process: a long multirun keeps the digest of the code it has loaded,
    so files edited under it mid-run cannot label its sweeps as the new code's.
    """
    root = Path(package_dir)
    h = hashlib.sha256()
    for p in sorted(q for q in root.rglob("*") if q.is_file() and "__pycache__" not in q.parts
                    and q.suffix in (".py", ".xml", ".stl", ".obj", ".yaml", ".json", ".npz", ".msgpack")):
        h.update(str(p.relative_to(root)).encode())
        h.update(p.read_bytes())
    return h.hexdigest()


def file_digest(path: str | Path) -> str:
    """SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def cache_key(inputs: dict[str, Any], code_digest: str) -> str:
    """Hex key of ``inputs`` (JSON-serialisable) and the simulator's code digest."""
    blob = json.dumps(inputs, sort_keys=True, default=str).encode() + code_digest.encode()
    return hashlib.sha256(blob).hexdigest()[:24]


def cached_sweep(cache_dir: str | Path | None, key: str, make: Callable[[], Sweep]) -> tuple[Sweep, bool]:
    """``(sweep, hit)``: the sweep stored under ``key``, else ``make()`` (stored for next time).

    ``cache_dir=None`` disables the cache (always ``make()``).
    """
    if cache_dir is None:
        return make(), False
    path = Path(cache_dir) / f"sweep-{key}.npz"
    if path.exists():
        try:
            return load_sweep(path), True
        except SweepError as e:
            log.warning("sweep cache: %s is unreadable (%s); simulating again", path, e)
    sweep = make()
    save_sweep(sweep, path)
    return sweep, False
