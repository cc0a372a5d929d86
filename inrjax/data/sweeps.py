"""Save and load a :class:`~inrjax.types.Sweep` as one ``.npz`` file.

The file holds the arrays plus a JSON header (``__meta__``) with the format
version, the geometry, ``num_classes`` and the free-form metadata. Round-trips
are exact (same dtypes, same bits). Writes are atomic.
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path

import numpy as np

from inrjax.io.atomic import write_npz
from inrjax.types import ProbeGeometry, Sweep, SweepError

FORMAT = "inrjax.sweep"
VERSION = 1
_ARRAYS = ("frames", "labels", "W_T_I", "P_T_I", "timestamps", "valid")
_OPTIONAL = ("trajectory", "force", "button", "pixel_mask")


def save_sweep(sweep: Sweep, path: str | os.PathLike) -> Path:
    """Write ``sweep`` to ``path`` (``.npz``) atomically; returns the path."""
    path = Path(path)
    meta = {
        "format": FORMAT,
        "version": VERSION,
        "geometry": sweep.geometry.to_dict(),
        "num_classes": int(sweep.num_classes),
        "metadata": sweep.metadata,
    }
    arrays = {k: np.asarray(getattr(sweep, k)) for k in _ARRAYS}
    arrays.update({k: np.asarray(getattr(sweep, k)) for k in _OPTIONAL if getattr(sweep, k) is not None})
    arrays["__meta__"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    write_npz(path, **arrays)
    return path


def load_sweep(path: str | os.PathLike, *, validate: bool = True, require_labels: bool = True) -> Sweep:
    """Read a sweep written by :func:`save_sweep`.

    Raises:
      SweepError: the file is missing, truncated, corrupt, of another format or
        version, lacks a field, or (with ``validate``) holds an invalid sweep.
    """
    path = Path(path)
    if not path.exists():
        raise SweepError(f"{path}: no such sweep file")
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, EOFError, ValueError, OSError, zipfile.LargeZipFile) as e:
        raise SweepError(f"{path}: not a readable sweep file (truncated or corrupt: {e})") from e
    except Exception as e:  # zlib.error and friends from a damaged member
        raise SweepError(f"{path}: corrupt sweep file ({type(e).__name__}: {e})") from e
    if "__meta__" not in data:
        raise SweepError(f"{path}: missing '__meta__' header; not an inrjax sweep file")
    try:
        meta = json.loads(data.pop("__meta__").tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise SweepError(f"{path}: '__meta__' header is not valid JSON") from e
    if meta.get("format") != FORMAT:
        raise SweepError(f"{path}: format is {meta.get('format')!r}, expected {FORMAT!r}")
    if meta.get("version") != VERSION:
        raise SweepError(
            f"{path}: sweep file version {meta.get('version')!r}, this inrjax reads version {VERSION}"
        )
    missing = [k for k in _ARRAYS if k not in data]
    if missing:
        raise SweepError(f"{path}: missing field(s) {missing}")
    sweep = Sweep(
        **{k: data[k] for k in _ARRAYS},
        **{k: data.get(k) for k in _OPTIONAL},
        geometry=ProbeGeometry.from_dict(meta["geometry"]),
        num_classes=int(meta["num_classes"]),
        metadata=meta.get("metadata", {}),
    )
    if validate:
        sweep.validate(require_labels=require_labels)
    return sweep
