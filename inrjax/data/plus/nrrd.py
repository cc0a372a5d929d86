"""NRRD (``.seq.nrrd``) PLUS sequences, read and written with ``pynrrd``.

A PLUS ``.seq.nrrd`` holds the frames as a ``sizes: W H N`` stack (``kinds: domain domain list``)
and every per-frame field as a NRRD key/value pair ``Seq_FrameNNNN_<Field>:=value``; pynrrd keeps
those as strings, in the order they were written.
"""

from __future__ import annotations

import zlib
from pathlib import Path

import nrrd
import numpy as np

from inrjax.io.atomic import atomic_path
from inrjax.types import SweepError

_UINT8 = ("uint8", "unsigned char", "uchar", "uint8_t")


def read_nrrd(path: Path) -> tuple[np.ndarray, dict[str, str]]:
    """Read a PLUS ``.seq.nrrd`` -> ``(frames [N, H, W] uint8, fields)``; the fields are the key/value
    pairs (``Seq_Frame...``, ``UltrasoundImageOrientation``) as strings.

    Raises:
      SweepError: not a NRRD file, truncated or corrupt, or not a stack of 8-bit grey frames.
    """
    try:
        data, header = nrrd.read(str(path), index_order="C")
    except (nrrd.NRRDError, OSError, EOFError, ValueError, zlib.error) as e:
        raise SweepError(f"{path}: not a readable NRRD sequence (truncated or corrupt: {e})") from e
    if header.get("type") not in _UINT8:
        raise SweepError(f"{path}: NRRD type {header.get('type')!r} unsupported (PLUS B-mode sequences are uint8)")
    if data.ndim == 2:
        data = data[None]
    kinds = list(header.get("kinds") or [])
    if data.ndim != 3 or "RGB-color" in kinds:
        raise SweepError(f"{path}: expected a stack of 2D grey frames, got sizes {list(header.get('sizes', []))}")
    standard = {"type", "dimension", "sizes", "kinds", "encoding", "endian", "space", "space directions",
                "space origin", "spacings", "space dimension", "content"}
    fields = {k: str(v) for k, v in header.items() if k not in standard}
    fields.setdefault("UltrasoundImageOrientation", "MF")
    return np.ascontiguousarray(data.astype(np.uint8, copy=False)), fields


def write_nrrd(path: Path, frames: np.ndarray, fields: dict[str, str], *, compress: bool = True) -> Path:
    """Write ``frames [N, H, W] uint8`` and the per-frame ``fields`` as a PLUS ``.seq.nrrd``, atomically."""
    header = {"kinds": ["domain", "domain", "list"], "encoding": "gzip" if compress else "raw",
              **{k: str(v) for k, v in fields.items()}}
    with atomic_path(path) as tmp:
        nrrd.write(str(tmp), np.ascontiguousarray(frames, np.uint8), header, index_order="C")
    return path
