"""Reading a PLUS sequence file into a :class:`PlusSequence`: frames and per-frame fields.

A PLUS sequence is one image stack ``[N, H, W]`` (uint8 here) plus per-frame text fields
``Seq_FrameNNNN_<Field> = value``: ``<A>To<B>Transform`` (16 numbers, row-major 4x4, maps
frame A to frame B, mm), ``<A>To<B>TransformStatus`` (``OK`` / ``INVALID``), ``Timestamp``
(s) and ``ImageStatus``. Frames stored in another orientation than ``MF`` (``UF``, ``MN``,
``UN``) are flipped to ``MF`` on read, as PLUS does.
"""

from __future__ import annotations

import dataclasses
import os
import re
from pathlib import Path

import numpy as np

from inrjax.data.plus.metaimage import read_metaimage
from inrjax.data.plus.nrrd import read_nrrd
from inrjax.types import SweepError

_FRAME_KEY = re.compile(r"^Seq_Frame(\d+)_(.+)$")
_ORIENTATIONS = {"MF": (False, False), "UF": (False, True), "MN": (True, False), "UN": (True, True)}


@dataclasses.dataclass
class PlusSequence:
    """The raw content of one PLUS sequence file.

    Attributes:
      path: the file read.
      frames: ``[N, H, W]`` uint8, in ``MF`` orientation (flipped from ``orientation``).
      transforms: ``"AToB"`` -> ``[N, 4, 4]`` float64 (maps A to B, mm); NaN where a frame lacks it.
      transform_ok: ``"AToB"`` -> ``[N]`` bool, status ``OK`` (missing field counts as OK when
        the matrix is present, as in PLUS).
      timestamps: ``[N]`` float64 s (NaN where missing).
      image_ok: ``[N]`` bool, ``ImageStatus`` is ``OK`` (or absent).
      orientation: ``UltrasoundImageOrientation`` as written in the file (e.g. ``"MFA"``).
      header: the global (non per-frame) header fields.
      frame_fields: per frame, every raw ``Seq_FrameNNNN_*`` field.
    """

    path: Path
    frames: np.ndarray
    transforms: dict[str, np.ndarray]
    transform_ok: dict[str, np.ndarray]
    timestamps: np.ndarray
    image_ok: np.ndarray
    orientation: str
    header: dict[str, str]
    frame_fields: list[dict[str, str]]

    @property
    def num_frames(self) -> int:
        return int(self.frames.shape[0])


def parse_matrix(text: str, where: str) -> np.ndarray:
    """``[4, 4]`` float64 of 16 row-major numbers (a PLUS transform); ``where`` names it in errors."""
    try:
        vals = np.array([float(v) for v in text.split()], np.float64)
    except ValueError as e:
        raise SweepError(f"{where}: transform is not 16 numbers: {text[:80]!r}") from e
    if vals.size != 16:
        raise SweepError(f"{where}: transform has {vals.size} numbers, expected 16")
    return vals.reshape(4, 4)


def to_mf(frames: np.ndarray, orientation: str) -> np.ndarray:
    """Flip ``frames [N, H, W]`` from a PLUS ``orientation`` (``MF``/``UF``/``MN``/``UN``,
    optional third letter) to ``MF``. The operation is its own inverse."""
    key = orientation.strip().upper()[:2] or "MF"
    if key not in _ORIENTATIONS:
        raise SweepError(f"UltrasoundImageOrientation {orientation!r} is not one of MF, UF, MN, UN")
    flip_rows, flip_cols = _ORIENTATIONS[key]
    out = frames
    if flip_rows:
        out = out[:, ::-1, :]
    if flip_cols:
        out = out[:, :, ::-1]
    return np.ascontiguousarray(out)


def read_sequence(path: str | os.PathLike) -> PlusSequence:
    """Read a PLUS sequence file (``.mha``/``.mhd`` MetaImage, zlib or raw; ``.nrrd``).

    Raises:
      SweepError: missing, truncated or corrupt file, bad per-frame field; the message names the file.
    """
    path = Path(path)
    if not path.exists():
        raise SweepError(f"{path}: no such PLUS sequence file")
    name = path.name.lower()
    if name.endswith(".nrrd"):
        arr, meta = read_nrrd(path)
    elif name.endswith((".mha", ".mhd")):
        arr, meta = read_metaimage(path)
    else:
        raise SweepError(f"{path}: unknown sequence file type (expected .mha, .mhd or .nrrd)")
    if arr.dtype != np.uint8:
        raise SweepError(f"{path}: pixel type {arr.dtype} unsupported (PLUS B-mode sequences are uint8)")
    n = arr.shape[0]
    per_frame: list[dict[str, str]] = [{} for _ in range(n)]
    header: dict[str, str] = {}
    for key, value in meta.items():
        m = _FRAME_KEY.match(key)
        if not m:
            header[key] = value
            continue
        i = int(m.group(1))
        if i >= n:
            raise SweepError(f"{path}: field {key} names frame {i} but the file holds {n} frames")
        per_frame[i][m.group(2)] = value
    orientation = header.get("UltrasoundImageOrientation", "MF")
    frames = to_mf(arr, orientation)

    names = sorted({k[: -len("Transform")] for f in per_frame for k in f if k.endswith("Transform")})
    transforms: dict[str, np.ndarray] = {}
    transform_ok: dict[str, np.ndarray] = {}
    for tn in names:
        mats = np.full((n, 4, 4), np.nan)
        ok = np.zeros(n, bool)
        for i, f in enumerate(per_frame):
            text = f.get(tn + "Transform")
            if text is None:
                continue
            mats[i] = parse_matrix(text, f"{path}: frame {i} field {tn}Transform")
            ok[i] = f.get(tn + "TransformStatus", "OK").strip().upper() == "OK"
        transforms[tn] = mats
        transform_ok[tn] = ok & np.isfinite(mats).all(axis=(1, 2))
    ts = np.full(n, np.nan)
    image_ok = np.ones(n, bool)
    for i, f in enumerate(per_frame):
        if "Timestamp" in f:
            try:
                ts[i] = float(f["Timestamp"])
            except ValueError as e:
                raise SweepError(f"{path}: frame {i} Timestamp {f['Timestamp']!r} is not a number") from e
        image_ok[i] = f.get("ImageStatus", "OK").strip().upper() == "OK"
    return PlusSequence(path, frames, transforms, transform_ok, ts, image_ok, orientation, header, per_frame)
