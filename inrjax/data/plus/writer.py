"""Writing a :class:`~inrjax.types.Sweep` as a PLUS sequence (``.igs.mha`` / ``.seq.mha`` MetaImage, ``.seq.nrrd``)."""

from __future__ import annotations

import os
import zlib
from pathlib import Path

import numpy as np

from inrjax.data.plus.nrrd import write_nrrd
from inrjax.data.plus.sweep import frames_to_uint8
from inrjax.io.atomic import atomic_path
from inrjax.types import Sweep, SweepError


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
    """Write ``sweep`` as a PLUS sequence (``.igs.mha`` / ``.seq.mha`` MetaImage, or ``.seq.nrrd``), atomically;
    the format follows the file name, and any other suffix is refused before anything is written.

    Per frame it writes ``ImageToReferenceTransform`` (``W_T_I``), ``ProbeToReferenceTransform``
    (``W_T_P``) and ``ImageToProbeTransform`` (``P_T_I``), each with a ``...TransformStatus``
    (``OK``/``INVALID`` from ``valid``), ``Timestamp`` and ``ImageStatus``; frames in ``MF``
    orientation as uint8 (``round(255 * frames)``), zlib-compressed unless ``compress=False``.

    The header is written by hand, not by SimpleITK: PLUS reads fields PLUS itself writes
    (``Kinds = domain domain list``, ``UltrasoundImageOrientation = MFA``,
    ``CompressedDataSize``, ``Seq_FrameNNNN_*`` in frame order before ``ElementDataFile``),
    which ITK's MetaImage writer does not emit in that form; the format is plain text. A ``.seq.nrrd``
    carries the same per-frame fields as NRRD key/value pairs (:mod:`.nrrd`, pynrrd).
    """
    path = Path(path)
    name = path.name.lower()
    if not name.endswith((".mha", ".mhd", ".nrrd")):
        raise SweepError(f"{path}: a PLUS sequence is written as .igs.mha, .seq.mha or .seq.nrrd, not "
                         f"{''.join(path.suffixes) or 'a file without suffix'}")
    data8 = frames_to_uint8(sweep.frames)
    n, h, w = data8.shape
    fields = frame_fields(sweep, image_frame, probe_frame, reference_frame)
    if name.endswith(".nrrd"):
        return write_nrrd(path, data8, {"UltrasoundImageOrientation": "MFA", **fields}, compress=compress)
    payload = zlib.compress(np.ascontiguousarray(data8).tobytes(), 6) if compress else data8.tobytes()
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
    lines += [f"{k} = {v}" for k, v in fields.items()]
    lines.append("ElementDataFile = LOCAL")
    blob = ("\n".join(lines) + "\n").encode("ascii") + payload
    with atomic_path(path) as tmp:
        tmp.write_bytes(blob)
    return path


def frame_fields(sweep: Sweep, image_frame: str, probe_frame: str, reference_frame: str) -> dict[str, str]:
    """The per-frame fields ``Seq_FrameNNNN_<Field>`` -> text, in PLUS's order: the three transforms of
    the chain with their status (``valid``), ``Timestamp`` and ``ImageStatus``."""
    P_T_I = np.asarray(sweep.P_T_I, np.float64)
    W_T_P = np.asarray(sweep.W_T_I, np.float64) @ np.linalg.inv(P_T_I)
    valid = np.asarray(sweep.valid, bool)
    fields: dict[str, str] = {}
    for i in range(sweep.num_frames):
        p = f"Seq_Frame{i:04d}_"
        st = "OK" if valid[i] else "INVALID"
        for name, T, s in (
            (f"{image_frame}To{reference_frame}", sweep.W_T_I[i], st),
            (f"{probe_frame}To{reference_frame}", W_T_P[i], st),
            (f"{image_frame}To{probe_frame}", P_T_I, "OK"),
        ):
            fields[f"{p}{name}Transform"] = _fmt_matrix(T)
            fields[f"{p}{name}TransformStatus"] = s
        fields[f"{p}Timestamp"] = repr(float(sweep.timestamps[i]))
        fields[f"{p}ImageStatus"] = "OK"
    return fields
