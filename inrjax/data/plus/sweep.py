"""A PLUS sequence (+ config) as a :class:`~inrjax.types.Sweep`, and back to uint8 grey levels.

``W`` = the PLUS ``Reference`` frame, ``P_T_I`` = ``ImageToProbe``, ``W_T_I`` =
``ImageToReference``, frames as float32 in [0, 1] (``uint8 / 255``;
``metadata["intensity_scale"] = 255`` undoes it exactly, :func:`frames_to_uint8`). A PLUS file
has no segmentation, so ``labels`` are all zero: validate such sweeps with
``sweep.validate(require_labels=False)``.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from inrjax.baselines.compounding.image_mask import pixel_mask
from inrjax.baselines.compounding.options import CompoundingOptions
from inrjax.data.plus.config import PlusConfig, read_plus_config
from inrjax.data.plus.sequence import PlusSequence, read_sequence
from inrjax.data.plus.transforms import require_valid_frames, transform_chain
from inrjax.data.validation import RIGID_TOL
from inrjax.types import UINT8_SCALE, ProbeGeometry, Sweep, SweepError

INTENSITY_SCALE = UINT8_SCALE  # uint8 grey level -> [0, 1]


def linear_geometry(P_T_I: np.ndarray, image_shape: tuple[int, int]) -> ProbeGeometry:
    """A linear :class:`ProbeGeometry` of an ``(H, W)`` image whose pixel spacing is the
    column norms of ``P_T_I`` (mm per column, mm per row)."""
    h, w = image_shape
    sx = float(np.linalg.norm(P_T_I[:3, 0]))
    sy = float(np.linalg.norm(P_T_I[:3, 1]))
    return ProbeGeometry(kind="linear", width_px=w, height_px=h, depth_mm=sy * (h - 1), width_mm=sx * (w - 1))


def config_pixel_mask(config: PlusConfig | None, image_shape: tuple[int, int]) -> np.ndarray | None:
    """``[H, W]`` bool: the pixels PLUS would paste under ``config``'s ``VolumeReconstruction`` element (its
    fan: ``FanAngles``, ``FanOrigin``, ``FanRadiusStart``/``Stop``, and its clip rectangle); None without
    the element. The INR trains on these pixels only, as compounding pastes only them."""
    if config is None or not config.volume_reconstruction:
        return None
    try:
        opts = CompoundingOptions.from_plus(config.volume_reconstruction, config.hole_filling)
    except ValueError as e:
        raise SweepError(f"{config.path}: {e}") from e
    mask = pixel_mask(image_shape, opts)
    if not mask.any():
        raise SweepError(f"{config.path}: the VolumeReconstruction fan and clip rectangle leave no pixel of the "
                         f"{image_shape[1]}x{image_shape[0]} (WxH) frames")
    return mask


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
    :func:`linear_geometry` of ``P_T_I``; ``pixel_mask`` is the config's fan and clip rectangle
    (:func:`config_pixel_mask`).
    """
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
        pixel_mask=config_pixel_mask(config, seq.frames.shape[1:]),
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
