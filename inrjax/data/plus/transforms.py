"""PLUS's transform repository: ``ImageToReference`` and the like, chained from a sequence's
per-frame transforms and a config's ``CoordinateDefinitions``, with per-frame validity."""

from __future__ import annotations

import re
from collections import deque

import numpy as np

from inrjax.data.plus.config import PlusConfig
from inrjax.data.plus.sequence import PlusSequence
from inrjax.types import SweepError

# PLUS splits "<From>To<To>" at the first "To" that is followed by an upper-case letter.
_TRANSFORM_NAME = re.compile(r"^([A-Z0-9][A-Za-z0-9]*?)To([A-Z][A-Za-z0-9]*)$")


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
