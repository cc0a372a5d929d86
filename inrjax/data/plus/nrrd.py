"""NRRD (``.seq.nrrd``) PLUS sequences, parsed by hand."""

from __future__ import annotations

import gzip
import zlib
from pathlib import Path

import numpy as np

from inrjax.types import SweepError


def read_nrrd(path: Path) -> tuple[np.ndarray, dict[str, str]]:
    """Read a PLUS ``.seq.nrrd``.

    Hand-parsed: ITK's NRRD reader treats a non-spatial ``list`` axis (PLUS's frame axis)
    as pixel components or rejects it, and loses the ``key:=value`` per-frame fields' order;
    the NRRD header is plain text and the payload raw or gzip.
    """
    raw = path.read_bytes()
    if not raw.startswith(b"NRRD"):
        raise SweepError(f"{path}: not a NRRD file (no 'NRRD' magic)")
    sep = raw.find(b"\n\n")
    if sep < 0:
        raise SweepError(f"{path}: NRRD header has no terminating blank line (truncated?)")
    lines = raw[:sep].decode("latin-1").splitlines()[1:]
    fields: dict[str, str] = {}
    for line in lines:
        if not line or line.startswith("#"):
            continue
        if ":=" in line:
            k, v = line.split(":=", 1)
        elif ":" in line:
            k, v = line.split(":", 1)
        else:
            raise SweepError(f"{path}: malformed NRRD header line {line[:80]!r}")
        fields[k.strip()] = v.strip()
    payload = raw[sep + 2 :]
    try:
        sizes = [int(v) for v in fields["sizes"].split()]
    except (KeyError, ValueError) as e:
        raise SweepError(f"{path}: missing or bad NRRD 'sizes' field") from e
    ntype = fields.get("type", "unsigned char")
    if ntype not in ("unsigned char", "uchar", "uint8", "uint8_t"):
        raise SweepError(f"{path}: NRRD type {ntype!r} unsupported (expected unsigned char)")
    enc = fields.get("encoding", "raw")
    try:
        if enc in ("gzip", "gz"):
            data = gzip.decompress(payload)
        elif enc == "raw":
            data = payload
        else:
            raise SweepError(f"{path}: NRRD encoding {enc!r} unsupported (raw or gzip)")
    except (OSError, EOFError, zlib.error) as e:
        raise SweepError(f"{path}: corrupt or truncated gzip pixel data ({e})") from e
    want = int(np.prod(sizes))
    if len(data) < want:
        raise SweepError(f"{path}: truncated: pixel data is {len(data)} bytes, sizes need {want}")
    arr = np.frombuffer(data[:want], np.uint8).reshape(sizes[::-1])
    if arr.ndim == 2:
        arr = arr[None]
    if fields.get("kinds", "").split()[:1] == ["RGB-color"] or arr.ndim != 3:
        raise SweepError(f"{path}: expected a stack of 2D grey frames, got sizes {sizes}")
    meta = dict(fields)
    if "UltrasoundImageOrientation" not in meta:
        meta["UltrasoundImageOrientation"] = "MF"
    return np.ascontiguousarray(arr), meta
