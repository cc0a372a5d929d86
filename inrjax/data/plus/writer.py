"""Writing a :class:`~inrjax.types.Sweep` as a PLUS sequence metafile (``.igs.mha``)."""

from __future__ import annotations

import os
import zlib
from pathlib import Path

import numpy as np

from inrjax.data.plus.sweep import frames_to_uint8
from inrjax.io.atomic import atomic_path
from inrjax.types import Sweep


def _fmt_matrix(T: np.ndarray) -> str:
    return " ".join(repr(float(v)) for v in np.asarray(T, np.float64).reshape(-1))


def write_sequence(
    sweep: Sweep,
    path: str | os.PathLike,
    *,
    compress: bool = True,
    image_frame: str = "Image",
    probe_frame: str = "Probe",
    reference_frame: str = "Reference",
) -> Path:
    """Write ``sweep`` as a PLUS sequence metafile (``.igs.mha`` / ``.seq.mha``), atomically.

    Per frame it writes ``ImageToReferenceTransform`` (``W_T_I``), ``ProbeToReferenceTransform``
    (``W_T_P``) and ``ImageToProbeTransform`` (``P_T_I``), each with a ``...TransformStatus``
    (``OK``/``INVALID`` from ``valid``), ``Timestamp`` and ``ImageStatus``; frames in ``MF``
    orientation as uint8 (``round(255 * frames)``), zlib-compressed unless ``compress=False``.

    The header is written by hand, not by SimpleITK: PLUS reads fields PLUS itself writes
    (``Kinds = domain domain list``, ``UltrasoundImageOrientation = MFA``,
    ``CompressedDataSize``, ``Seq_FrameNNNN_*`` in frame order before ``ElementDataFile``),
    which ITK's MetaImage writer does not emit in that form; the format is plain text.
    """
    path = Path(path)
    data8 = frames_to_uint8(sweep.frames)
    n, h, w = data8.shape
    payload = zlib.compress(np.ascontiguousarray(data8).tobytes(), 6) if compress else data8.tobytes()
    P_T_I = np.asarray(sweep.P_T_I, np.float64)
    W_T_P = np.asarray(sweep.W_T_I, np.float64) @ np.linalg.inv(P_T_I)
    lines = [
        "ObjectType = Image",
        "NDims = 3",
        "AnatomicalOrientation = RAI",
        "BinaryData = True",
        "BinaryDataByteOrderMSB = False",
        "CenterOfRotation = 0 0 0",
        f"CompressedData = {'True' if compress else 'False'}",
    ]
    if compress:
        lines.append(f"CompressedDataSize = {len(payload)}")
    lines += [
        f"DimSize = {w} {h} {n}",
        "ElementNumberOfChannels = 1",
        "ElementSpacing = 1 1 1",
        "ElementType = MET_UCHAR",
        "Kinds = domain domain list",
        "Offset = 0 0 0",
        "TransformMatrix = 1 0 0 0 1 0 0 0 1",
        "UltrasoundImageOrientation = MFA",
        "UltrasoundImageType = BRIGHTNESS",
    ]
    valid = np.asarray(sweep.valid, bool)
    for i in range(n):
        p = f"Seq_Frame{i:04d}_"
        st = "OK" if valid[i] else "INVALID"
        for name, T, s in (
            (f"{image_frame}To{reference_frame}", sweep.W_T_I[i], st),
            (f"{probe_frame}To{reference_frame}", W_T_P[i], st),
            (f"{image_frame}To{probe_frame}", P_T_I, "OK"),
        ):
            lines.append(f"{p}{name}Transform = {_fmt_matrix(T)}")
            lines.append(f"{p}{name}TransformStatus = {s}")
        lines.append(f"{p}Timestamp = {float(sweep.timestamps[i])!r}")
        lines.append(f"{p}ImageStatus = OK")
    lines.append("ElementDataFile = LOCAL")
    blob = ("\n".join(lines) + "\n").encode("ascii") + payload
    with atomic_path(path) as tmp:
        tmp.write_bytes(blob)
    return path
