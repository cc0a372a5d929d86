"""MetaImage (``.mha``/``.mhd``) PLUS sequences: pixels via SimpleITK, header checked by hand first."""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np

from inrjax.types import SweepError


def _read_text_header(path: Path, raw: bytes) -> tuple[list[tuple[str, str]], int]:
    """Parse ``key = value`` (MetaImage) lines up to ``ElementDataFile``; return (fields, data offset)."""
    fields: list[tuple[str, str]] = []
    pos = 0
    while True:
        end = raw.find(b"\n", pos)
        if end < 0:
            raise SweepError(f"{path}: header ends without an 'ElementDataFile' line (truncated?)")
        line = raw[pos:end].decode("latin-1").rstrip("\r")
        pos = end + 1
        if not line.strip():
            continue
        if "=" not in line:
            raise SweepError(f"{path}: malformed MetaImage header line {line[:80]!r}")
        key, value = (s.strip() for s in line.split("=", 1))
        fields.append((key, value))
        if key == "ElementDataFile":
            return fields, pos
        if pos > 64 * 1024 * 1024:  # a header beyond 64 MiB is not a MetaImage header
            raise SweepError(f"{path}: no MetaImage header found")


def read_metaimage(path: Path) -> tuple[np.ndarray, dict[str, str]]:
    """Read a MetaImage sequence: pixels via SimpleITK, all header fields (it keeps them)."""
    import SimpleITK as sitk

    raw = path.read_bytes()
    # Pre-check the header ourselves: ITK's messages for a short or damaged file do not say
    # which part is wrong, and a truncated raw file must not be read silently.
    fields, offset = _read_text_header(path, raw)
    hdr = dict(fields)
    if hdr.get("ElementDataFile", "LOCAL") == "LOCAL":
        payload = len(raw) - offset
        try:
            dims = [int(v) for v in hdr["DimSize"].split()]
        except (KeyError, ValueError) as e:
            raise SweepError(f"{path}: missing or bad 'DimSize' header field") from e
        if hdr.get("CompressedData", "False").lower() == "true":
            want = int(hdr.get("CompressedDataSize", "0") or 0)
            if want and payload < want:
                raise SweepError(
                    f"{path}: truncated: compressed pixel data is {payload} bytes, header says {want}"
                )
            # ITK only logs "Uncompress failed" and returns garbage on a damaged zlib stream,
            # so inflate it once here to fail loudly.
            need = int(np.prod(dims)) * int(hdr.get("ElementNumberOfChannels", "1"))
            try:
                got = len(zlib.decompress(raw[offset : offset + (want or payload)]))
            except zlib.error as e:
                raise SweepError(f"{path}: corrupt zlib pixel data ({e})") from e
            if got < need:
                raise SweepError(f"{path}: truncated: pixel data inflates to {got} bytes, DimSize needs {need}")
        else:
            etype = hdr.get("ElementType", "MET_UCHAR")
            size = {"MET_UCHAR": 1, "MET_CHAR": 1, "MET_USHORT": 2, "MET_SHORT": 2, "MET_FLOAT": 4}.get(etype, 1)
            ncomp = int(hdr.get("ElementNumberOfChannels", "1"))
            want = int(np.prod(dims)) * size * ncomp
            if payload < want:
                raise SweepError(f"{path}: truncated: pixel data is {payload} bytes, DimSize needs {want}")
    try:
        reader = sitk.ImageFileReader()
        reader.SetFileName(str(path))
        img = reader.Execute()
    except RuntimeError as e:
        msg = str(e).strip().splitlines()[-1] if str(e).strip() else type(e).__name__
        raise SweepError(f"{path}: corrupt MetaImage sequence (SimpleITK: {msg})") from e
    meta = {k: reader.GetMetaData(k) for k in reader.GetMetaDataKeys()}
    meta.update({k: v for k, v in hdr.items() if k not in meta})
    arr = sitk.GetArrayFromImage(img)
    if arr.ndim == 2:  # a single 2D frame
        arr = arr[None]
    if arr.ndim == 4 and arr.shape[-1] == 1:
        arr = arr[..., 0]
    if arr.ndim != 3:
        raise SweepError(f"{path}: expected a stack of 2D grey frames, got array shape {list(arr.shape)}")
    return arr, meta
