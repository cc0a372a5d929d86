"""PLUS toolkit sequence files (``.igs.mha`` / ``.seq.mha`` / ``.seq.nrrd``) and config XML.

A PLUS sequence is one image stack ``[N, H, W]`` (uint8 here) plus per-frame text fields
``Seq_FrameNNNN_<Field> = value``: ``<A>To<B>Transform`` (16 numbers, row-major 4x4, maps
frame A to frame B, mm), ``<A>To<B>TransformStatus`` (``OK`` / ``INVALID``), ``Timestamp``
(s) and ``ImageStatus``. The calibration ``ImageToProbe`` usually lives in the device-set
config XML (``CoordinateDefinitions``), with the ``VolumeReconstruction`` settings.

Conventions (PLUS): pixel ``(x, y)`` = (column, row) of the image in ``MF`` orientation
(x towards the transducer's marked side, y away from the transducer); pixel centres sit
at integer coordinates and the image spacing is 1, so ``ImageToProbe`` carries the mm scale.
Frames stored in another orientation (``UF``, ``MN``, ``UN``) are flipped to ``MF`` on read,
as PLUS does. ``ImageToReference = inv(ReferenceToTracker) @ ProbeToTracker @ ImageToProbe``
is found by walking the graph of available transforms (like PLUS's transform repository).

Mapping to :class:`~inrjax.types.Sweep`: ``W`` = the PLUS ``Reference`` frame,
``P_T_I`` = ``ImageToProbe``, ``W_T_I`` = ``ImageToReference``, frames as float32 in [0, 1]
(``uint8 / 255``; ``metadata["intensity_scale"] = 255`` undoes it exactly). A PLUS file has
no segmentation, so ``labels`` are all zero: validate such sweeps with
``sweep.validate(require_labels=False)``.
"""

from __future__ import annotations

import dataclasses
import gzip
import os
import re
import xml.etree.ElementTree as ET
import zlib
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np

from inrjax.io.atomic import atomic_path
from inrjax.types import RIGID_TOL, UINT8_SCALE, ProbeGeometry, Sweep, SweepError

INTENSITY_SCALE = UINT8_SCALE  # uint8 grey level -> [0, 1]
_FRAME_KEY = re.compile(r"^Seq_Frame(\d+)_(.+)$")
# PLUS splits "<From>To<To>" at the first "To" that is followed by an upper-case letter.
_TRANSFORM_NAME = re.compile(r"^([A-Z0-9][A-Za-z0-9]*?)To([A-Z][A-Za-z0-9]*)$")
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


@dataclasses.dataclass(frozen=True)
class PlusConfig:
    """What inrjax uses from a PLUS device-set config XML.

    Attributes:
      path: the file read.
      coordinate_definitions: ``(From, To)`` -> ``[4, 4]`` float64 (maps From to To, mm).
      volume_reconstruction: attributes of the ``VolumeReconstruction`` element (raw strings).
      hole_filling: attributes of each ``HoleFilling/HoleFillingElement``, in order.
    """

    path: Path | None
    coordinate_definitions: dict[tuple[str, str], np.ndarray]
    volume_reconstruction: dict[str, str]
    hole_filling: tuple[dict[str, str], ...] = ()


# ----------------------------------------------------------------------------- reading


def _parse_matrix(text: str, where: str) -> np.ndarray:
    try:
        vals = np.array([float(v) for v in text.split()], np.float64)
    except ValueError as e:
        raise SweepError(f"{where}: transform is not 16 numbers: {text[:80]!r}") from e
    if vals.size != 16:
        raise SweepError(f"{where}: transform has {vals.size} numbers, expected 16")
    return vals.reshape(4, 4)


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


def _read_mha(path: Path) -> tuple[np.ndarray, dict[str, str]]:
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


def _read_nrrd(path: Path) -> tuple[np.ndarray, dict[str, str]]:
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
        arr, meta = _read_nrrd(path)
    elif name.endswith((".mha", ".mhd")):
        arr, meta = _read_mha(path)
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
            mats[i] = _parse_matrix(text, f"{path}: frame {i} field {tn}Transform")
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


def read_plus_config(path: str | os.PathLike) -> PlusConfig:
    """Read ``CoordinateDefinitions`` and ``VolumeReconstruction`` from a PLUS config XML."""
    path = Path(path)
    if not path.exists():
        raise SweepError(f"{path}: no such PLUS config file")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        raise SweepError(f"{path}: not valid XML ({e})") from e
    coords: dict[tuple[str, str], np.ndarray] = {}
    for el in root.iter("Transform"):
        if el.get("From") is None or el.get("To") is None or el.get("Matrix") is None:
            continue
        coords[(el.get("From"), el.get("To"))] = _parse_matrix(
            el.get("Matrix"), f"{path}: Transform {el.get('From')}To{el.get('To')}"
        )
    vr = root.find(".//VolumeReconstruction")
    attrs = dict(vr.attrib) if vr is not None else {}
    holes = tuple(dict(e.attrib) for e in vr.iter("HoleFillingElement")) if vr is not None else ()
    return PlusConfig(path, coords, attrs, holes)


# ----------------------------------------------------------------------------- transforms


def transform_chain(
    seq: PlusSequence, src: str, dst: str, config: PlusConfig | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """``dst_T_src [N, 4, 4]`` and its per-frame validity ``[N]`` from the sequence and config.

    Walks the shortest path between coordinate frames in the graph of per-frame transforms
    (these win over config entries of the same name) and config ``CoordinateDefinitions``;
    a path edge walked backwards is inverted. Validity is the AND of the edges' statuses.

    Raises:
      SweepError: no chain of transforms joins ``src`` to ``dst``.
    """
    n = seq.num_frames
    edges, steps = _chain_steps(seq, src, dst, config)
    T = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
    ok = np.ones(n, bool)
    for key, fwd in steps:
        mats, valid = edges[key]
        safe = np.where(np.isfinite(mats).all(axis=(1, 2))[:, None, None], mats, np.eye(4))
        if not fwd:
            with np.errstate(all="ignore"):
                det = np.linalg.det(safe)
            safe = np.where((np.abs(det) > 1e-12)[:, None, None], safe, np.eye(4))  # singular -> marked invalid below
            valid = valid & (np.abs(det) > 1e-12)
            safe = np.linalg.inv(safe)
        T = safe @ T
        ok &= valid
    return T, ok


def _chain_steps(seq: PlusSequence, src: str, dst: str, config: PlusConfig | None):
    """Edges ``(A, B) -> (mats [N, 4, 4], ok [N])`` and the path ``[((A, B), forward), ...]`` src -> dst."""
    n = seq.num_frames
    edges: dict[tuple[str, str], tuple[np.ndarray, np.ndarray]] = {}
    if config is not None:
        for (a, b), m in config.coordinate_definitions.items():
            edges[(a, b)] = (np.broadcast_to(m, (n, 4, 4)), np.ones(n, bool))
    for name, mats in seq.transforms.items():
        m = _TRANSFORM_NAME.match(name)
        if m:
            edges[(m.group(1), m.group(2))] = (mats, seq.transform_ok[name])
    adj: dict[str, list[tuple[str, tuple[str, str], bool]]] = {}
    for a, b in edges:
        adj.setdefault(a, []).append((b, (a, b), True))
        adj.setdefault(b, []).append((a, (a, b), False))
    prev: dict[str, tuple[str, tuple[str, str], bool] | None] = {src: None}
    queue = deque([src])
    while queue:
        node = queue.popleft()
        for nxt, key, fwd in adj.get(node, []):
            if nxt not in prev:
                prev[nxt] = (node, key, fwd)
                queue.append(nxt)
    if dst not in prev:
        have = sorted(f"{a}To{b}" for a, b in edges)
        where = seq.path if config is None else f"{seq.path} + {config.path}"
        raise SweepError(f"{where}: no chain of transforms from {src} to {dst} (have {have})")
    steps = []
    node = dst
    while prev[node] is not None:
        parent, key, fwd = prev[node]
        steps.append((key, fwd))
        node = parent
    return edges, steps[::-1]


class NoValidFramesError(SweepError):
    """Every frame of a PLUS sequence is unusable; the message names the file and the statuses."""


def require_valid_frames(
    seq: PlusSequence, valid: np.ndarray, src: str, dst: str, config: PlusConfig | None = None,
    *, timestamps: bool = True,
) -> None:
    """Raise :class:`NoValidFramesError` if ``valid [N]`` has no True frame, saying why: per
    transform on the ``src`` -> ``dst`` chain its non-OK statuses (or missing/singular matrix)
    and frame counts, then non-OK ``ImageStatus`` and (``timestamps``) missing ``Timestamp`` counts."""
    if np.any(valid):
        return
    n = seq.num_frames
    _, steps = _chain_steps(seq, src, dst, config)
    counts: dict[str, int] = {}
    for name in (f"{a}To{b}" for (a, b), _ in steps if f"{a}To{b}" in seq.transforms):  # config edges are OK
        for f, ok in zip(seq.frame_fields, seq.transform_ok[name]):
            st = f.get(name + "TransformStatus", "OK").strip()
            key = f"{name}TransformStatus = {st}" if st.upper() != "OK" else f"{name}Transform missing or not finite"
            counts[key] = counts.get(key, 0) + (not ok)
    for f, ok in zip(seq.frame_fields, seq.image_ok):
        key = f"ImageStatus = {f.get('ImageStatus', '').strip()}"
        counts[key] = counts.get(key, 0) + (not ok)
    counts["Timestamp missing"] = int((~np.isfinite(seq.timestamps)).sum()) if timestamps else 0
    why = [f"{k} in {c} of {n} frames" for k, c in counts.items() if c] or [f"{src}To{dst} is singular in every frame"]
    raise NoValidFramesError(f"{seq.path}: no valid frame, all {n} are INVALID ({src} -> {dst}): " + "; ".join(why))


def linear_geometry(P_T_I: np.ndarray, image_shape: tuple[int, int]) -> ProbeGeometry:
    """A linear :class:`ProbeGeometry` of an ``(H, W)`` image whose pixel spacing is the
    column norms of ``P_T_I`` (mm per column, mm per row)."""
    h, w = image_shape
    sx = float(np.linalg.norm(P_T_I[:3, 0]))
    sy = float(np.linalg.norm(P_T_I[:3, 1]))
    return ProbeGeometry(kind="linear", width_px=w, height_px=h, depth_mm=sy * (h - 1), width_mm=sx * (w - 1))


def _is_rigid(T: np.ndarray) -> np.ndarray:
    R = T[:, :3, :3]
    err = np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3)).max(axis=(1, 2))
    bottom = np.abs(T[:, 3] - np.array([0.0, 0.0, 0.0, 1.0])).max(axis=1)
    return np.isfinite(T).all(axis=(1, 2)) & (err <= RIGID_TOL) & (bottom <= RIGID_TOL) & (np.linalg.det(R) > 0)


def sweep_from_sequence(
    seq: PlusSequence,
    config: PlusConfig | None = None,
    *,
    image_frame: str = "Image",
    probe_frame: str = "Probe",
    reference_frame: str = "Reference",
    geometry: ProbeGeometry | None = None,
) -> Sweep:
    """Build a :class:`Sweep` (``W`` = ``reference_frame``) from a PLUS sequence (+ config).

    ``W_T_I = ImageToReference``, ``P_T_I = ImageToProbe`` (taken at the first frame; it is
    a calibration constant). ``valid`` is False where a transform on the chain is INVALID
    or missing, or ``ImageStatus`` is not OK; such frames keep their pose only if it is
    rigid, else get ``W_T_I = P_T_I`` (identity probe pose) so the sweep still validates.
    A sequence with no valid frame raises :class:`NoValidFramesError`.
    Labels are zeros: call ``validate(require_labels=False)``. ``geometry`` defaults to
    :func:`linear_geometry` of ``P_T_I``.
    """
    n = seq.num_frames
    W_T_I, ok = transform_chain(seq, image_frame, reference_frame, config)
    valid = ok & seq.image_ok & np.isfinite(seq.timestamps)
    require_valid_frames(seq, valid, image_frame, reference_frame, config)
    P_T_I_all, ok_p = transform_chain(seq, image_frame, probe_frame, config)
    first = int(np.flatnonzero(ok_p)[0]) if ok_p.any() else 0
    P_T_I = np.array(P_T_I_all[first])
    if abs(np.linalg.det(P_T_I[:3, :3])) < 1e-12:
        raise SweepError(f"{seq.path}: {image_frame}To{probe_frame} calibration is singular")
    rigid = _is_rigid(W_T_I @ np.linalg.inv(P_T_I))
    W_T_I = np.where((valid | rigid)[:, None, None], W_T_I, P_T_I)
    bad = valid & ~rigid
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise SweepError(f"{seq.path}: frame {i} {probe_frame}To{reference_frame} pose is not rigid")
    if not np.isfinite(seq.timestamps).all():
        i = int(np.flatnonzero(~np.isfinite(seq.timestamps))[0])
        raise SweepError(f"{seq.path}: frame {i} has no Timestamp")
    geom = geometry or linear_geometry(P_T_I, seq.frames.shape[1:])
    meta: dict[str, Any] = {
        "source": str(seq.path),
        "format": "plus",
        "intensity_scale": INTENSITY_SCALE,
        "orientation": seq.orientation,
        "reference_frame": reference_frame,
        "transforms": sorted(seq.transforms),
    }
    return Sweep(
        frames=seq.frames.astype(np.float32) / np.float32(INTENSITY_SCALE),
        labels=np.zeros(seq.frames.shape, np.int32),
        W_T_I=W_T_I,
        P_T_I=P_T_I,
        timestamps=seq.timestamps.astype(np.float64),
        valid=valid,
        geometry=geom,
        metadata=meta,
    )


def read_plus_sweep(
    path: str | os.PathLike, config: str | os.PathLike | None = None, *, validate: bool = True, **kwargs: Any
) -> Sweep:
    """Read a PLUS sequence (and optional config XML) into a validated :class:`Sweep`."""
    cfg = read_plus_config(config) if config is not None else None
    sweep = sweep_from_sequence(read_sequence(path), cfg, **kwargs)
    if validate:
        sweep.validate(require_labels=False)
    return sweep


def frames_to_uint8(frames: np.ndarray) -> np.ndarray:
    """Invert the [0, 1] scaling: ``round(frames * 255)`` clipped to uint8 (uint8 passes through)."""
    frames = np.asarray(frames)
    if frames.dtype == np.uint8:
        return frames
    return np.clip(np.rint(frames.astype(np.float64) * INTENSITY_SCALE), 0, 255).astype(np.uint8)


# ----------------------------------------------------------------------------- writing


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
