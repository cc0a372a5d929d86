"""A folder of tracked frames as a :class:`~inrjax.types.Sweep` (``data=frames``).

Layout (names are fixed; only the frames and the poses are required)::

    images/ *.png | *.tif | *.tiff      one grey frame a file, in natural order (2.png before 10.png)
      or frames.npy [N, H, W] | frames.nii[.gz] [W, H, N] | frames.tif[f] (a multi-page stack)
    poses.npy [N, 4, 4] | poses.txt | poses.csv   a 4x4 a frame (16 numbers a row in text)
    masks/ ... or masks.npy | masks.nii[.gz] | masks.tif[f]   optional labels, same layout and size
      (or ``masks=`` a second PLUS sequence)
    timestamps.npy | timestamps.txt | timestamps.csv     optional, s, one a frame
    probe.yaml                           the probe and the poses' convention (:mod:`.probe_file`)

Frames become float32 in [0, 1] (8- and 16-bit by their range); mask pixels > 0 are the vessel
(class 1). The Ultra-NeRF synthetic layout (``images/`` + ``poses.npy``) loads with the shipped probe
file ``ultranerf_synthetic``.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

import numpy as np

from inrjax.data.frames.probe_file import ProbeFile, read_probe_file
from inrjax.data.plus.sequence import read_sequence
from inrjax.types import Sweep, SweepError

IMAGE_SUFFIXES = (".png", ".tif", ".tiff")
STACK_SUFFIXES = (".npy", ".nii", ".nii.gz", ".tif", ".tiff")


def _natural_key(p: Path) -> list[Any]:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", p.name)]


def _grey(img: np.ndarray, where: Path) -> np.ndarray:
    """``[H, W]`` float32 in [0, 1] of an image file's array (grey, or RGB(A) with equal channels)."""
    if img.ndim == 3 and img.shape[-1] in (3, 4):
        if not (img[..., 0] == img[..., 1]).all() or not (img[..., 0] == img[..., 2]).all():
            raise SweepError(f"{where}: a colour image; B-mode frames must be grey")
        img = img[..., 0]
    if img.ndim != 2:
        raise SweepError(f"{where}: expected a 2D grey image, got shape {list(img.shape)}")
    return _scaled(img, where)


def _scaled(arr: np.ndarray, where: Path) -> np.ndarray:
    if arr.dtype == np.uint8:
        return arr.astype(np.float32) / np.float32(255.0)
    if arr.dtype == np.uint16:
        return arr.astype(np.float32) / np.float32(65535.0)
    arr = np.asarray(arr, np.float32)
    if not np.isfinite(arr).all() or arr.min() < 0 or arr.max() > 1:
        raise SweepError(f"{where}: float intensities must be finite and in [0, 1]")
    return arr


def _find(folder: Path, stem: str, suffixes: tuple[str, ...]) -> Path | None:
    hits = [folder / f"{stem}{s}" for s in suffixes if (folder / f"{stem}{s}").exists()]
    if len(hits) > 1:
        raise SweepError(f"{folder}: both {hits[0].name} and {hits[1].name}; keep one")
    return hits[0] if hits else None


def read_stack(path: Path) -> np.ndarray:
    """``[N, H, W]`` of a folder of image files or a stack file; float32 [0, 1] (masks: raw values)."""
    import imageio.v3 as iio

    try:
        if path.is_dir():
            files = sorted((p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES), key=_natural_key)
            if not files:
                raise SweepError(f"{path}: no {', '.join(IMAGE_SUFFIXES)} images in the folder")
            images = [iio.imread(p) for p in files]
            shapes = {im.shape[:2] for im in images}
            if len(shapes) > 1:
                i = next(k for k, im in enumerate(images) if im.shape[:2] != images[0].shape[:2])
                raise SweepError(f"{files[i]}: image size {images[i].shape[1]}x{images[i].shape[0]} (WxH) differs "
                                 f"from {files[0].name}'s {images[0].shape[1]}x{images[0].shape[0]}")
            return np.stack([_grey(im, p) for im, p in zip(images, files)])
        name = path.name.lower()
        if name.endswith(".npy"):
            arr = np.load(path, allow_pickle=False)
        elif name.endswith((".nii", ".nii.gz")):
            import nibabel

            arr = np.asarray(nibabel.load(path).dataobj).transpose(2, 1, 0)  # NIfTI [W, H, N] -> [N, H, W]
        else:
            arr = iio.imread(path, index=None)
    except SweepError:
        raise
    except Exception as e:  # a damaged image file raises whatever its decoder raises
        raise SweepError(f"{path}: not a readable image stack ({type(e).__name__}: {e})") from e
    if arr.ndim != 3:
        raise SweepError(f"{path}: expected a stack [N, H, W] of grey frames, got shape {list(arr.shape)}")
    return _scaled(arr, path)


def read_masks(path: str | os.PathLike, shape: tuple[int, ...], frames_of: str | os.PathLike | None = None) -> np.ndarray:
    """``[N, H, W]`` int32 labels (pixels > 0: class 1) from a folder of label images, a stack file or a second
    PLUS sequence (``.mha``/``.mhd``/``.nrrd``); refused unless of the frames' ``shape`` (read from ``frames_of``)."""
    p = Path(path)
    masks = read_sequence(p).frames if p.name.lower().endswith((".mha", ".mhd", ".nrrd")) else read_stack(p)
    if masks.shape != tuple(shape):
        raise SweepError(f"{p}: masks of shape {list(masks.shape)} (N, H, W) for frames of {list(shape)}"
                         + (f" ({frames_of})" if frames_of is not None else ""))
    return (masks > 0).astype(np.int32)


def read_poses(path: Path, probe: ProbeFile) -> np.ndarray:
    """``[N, 4, 4]`` float64 probe -> world mm, in the probe file's convention, projected onto SO(3)."""
    try:
        if path.suffix == ".npy":
            raw = np.load(path, allow_pickle=False).astype(np.float64)
        else:
            raw = np.loadtxt(path, delimiter="," if path.suffix == ".csv" else None, ndmin=2, comments="#")
    except Exception as e:
        raise SweepError(f"{path}: not readable poses ({type(e).__name__}: {e})") from e
    if raw.ndim == 2 and raw.shape[1] == 16:
        raw = raw.reshape(-1, 4, 4)
    if raw.ndim != 3 or raw.shape[1:] != (4, 4):
        raise SweepError(f"{path}: expected a 4x4 pose a frame ([N, 4, 4], or 16 numbers a row), got "
                         f"shape {list(raw.shape)}")
    T = raw.transpose(0, 2, 1) if probe.layout == "column_major" else raw.copy()
    bad = ~np.isfinite(T).all(axis=(1, 2))
    if bad.any():
        raise SweepError(f"{path}: pose {int(np.flatnonzero(bad)[0])} is not finite")
    if np.abs(T[:, 3] - [0, 0, 0, 1]).max() > 1e-6:
        i = int(np.flatnonzero(np.abs(T[:, 3] - [0, 0, 0, 1]).max(1) > 1e-6)[0])
        raise SweepError(f"{path}: pose {i}'s last row is {T[i, 3].tolist()}, not [0, 0, 0, 1] (poses.layout?)")
    R = T[:, :3, :3]
    err = np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3)).max(axis=(1, 2))
    det = np.linalg.det(R)
    if (err > probe.orthonormal_tol).any() or (det <= 0).any():
        i = int(np.flatnonzero((err > probe.orthonormal_tol) | (det <= 0))[0])
        raise SweepError(f"{path}: pose {i} is not rigid (|R^T R - I| = {err[i]:.3g}, det {det[i]:.3g}; "
                         f"the probe file {probe.path.name} allows {probe.orthonormal_tol:g})")
    u, _, vt = np.linalg.svd(R)
    T[:, :3, :3] = u @ vt  # the nearest rotation
    if probe.units == "m":
        T[:, :3, 3] *= 1000.0
    if probe.maps == "world_to_probe":
        T = np.linalg.inv(T)
    return T


def read_frame_folder(folder: str | os.PathLike, probe: str | os.PathLike | None = None,
                      masks: str | os.PathLike | None = None, *, validate: bool = True) -> Sweep:
    """Read a frame folder (layout in the module docstring) into a :class:`Sweep`.

    Args:
      folder: the folder.
      probe: a probe YAML or a shipped probe's name; default ``folder/probe.yaml``.
      masks: the masks (a folder of images or a stack file); default ``folder/masks*`` if present.
    Raises:
      SweepError: a missing or unreadable file, frames and poses (or masks, timestamps) of different
        counts or sizes, a non-rigid pose, a bad probe file; the message names the file.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise SweepError(f"{folder}: no such frame folder")
    probe_path = Path(probe) if probe is not None else folder / "probe.yaml"
    if probe is None and not probe_path.exists():
        raise SweepError(f"{folder}: no probe.yaml in the folder; give data.probe (a probe YAML, or a shipped "
                         "one such as ultranerf_synthetic)")
    probe_file = read_probe_file(probe_path)
    frames_path = folder / "images" if (folder / "images").is_dir() else _find(folder, "frames", STACK_SUFFIXES)
    if frames_path is None:
        raise SweepError(f"{folder}: no frames (an images/ folder, or frames.npy / .nii[.gz] / .tif)")
    poses_path = _find(folder, "poses", (".npy", ".txt", ".csv"))
    if poses_path is None:
        raise SweepError(f"{folder}: no poses (poses.npy, poses.txt or poses.csv)")
    frames = read_stack(frames_path)
    n, h, w = frames.shape
    W_T_U = read_poses(poses_path, probe_file)
    if len(W_T_U) != n:
        raise SweepError(f"{poses_path}: {len(W_T_U)} poses for the {n} frames of {frames_path}")
    if masks is None:
        masks = folder / "masks" if (folder / "masks").is_dir() else _find(folder, "masks", STACK_SUFFIXES)
    labels = np.zeros((n, h, w), np.int32) if masks is None else read_masks(masks, frames.shape, frames_path)
    ts_path = _find(folder, "timestamps", (".npy", ".txt", ".csv"))
    if ts_path is not None:
        try:
            ts = (np.load(ts_path) if ts_path.suffix == ".npy" else np.loadtxt(ts_path, delimiter=None if
                  ts_path.suffix == ".txt" else ",")).astype(np.float64).reshape(-1)
        except Exception as e:
            raise SweepError(f"{ts_path}: not readable timestamps ({type(e).__name__}: {e})") from e
        if ts.shape != (n,):
            raise SweepError(f"{ts_path}: {ts.size} timestamps for {n} frames")
    else:
        ts = np.arange(n) / probe_file.frame_rate_hz
    I_to_U = probe_file.pose_T_image(h, w)
    sweep = Sweep(
        frames=frames, labels=labels, W_T_I=W_T_U @ I_to_U, P_T_I=I_to_U, timestamps=ts,
        valid=np.ones(n, bool), geometry=probe_file.geometry(h, w), num_classes=2,
        metadata={"source": str(folder), "format": "frames", "probe_file": str(probe_file.path),
                  "masks": None if masks is None else str(masks),
                  "timestamps": "file" if ts_path is not None else f"{probe_file.frame_rate_hz:g} Hz assumed"},
    )
    if validate:
        try:
            sweep.validate(require_labels=False)
        except SweepError as e:
            raise SweepError(f"{folder}: {e}") from e
    return sweep
