"""Device-side training data of one sweep: frames, labels, poses and sampling tables.

Everything is padded to static shapes with counts, so that several sweeps stack
into a cohort and sample *identically* to a fit of each alone (STYLE habit 5).
"""

from __future__ import annotations

import flax.struct
import jax
import jax.numpy as jnp
import numpy as np

from inrjax.data import calibration
from inrjax.types import Sweep

# Relative margin added to the sweep's bounding box before normalising to [-1, 1]^3,
# so that sampling slightly outside the imaged region stays inside the encoding's domain.
BOX_MARGIN = 0.02


@flax.struct.dataclass
class FitData:
    """Arrays one fit reads; all device arrays, shapes static per (N, H, W).

    Attributes:
      frames: ``[N, H, W]`` float32 intensities.
      labels: ``[N, H, W]`` int32.
      W_T_I: ``[N, 4, 4]`` float32, pixel -> world mm.
      slice_table: ``[N]`` int32, indices of the training slices first, then padding (0).
      num_slices: ``[]`` int32, how many entries of ``slice_table`` are real.
      pixel_table: ``[H*W]`` int32, flat indices of in-fan pixels first, then padding.
      num_pixels: ``[]`` int32, how many entries of ``pixel_table`` are real.
      pixel_weight: ``[H*W]`` float32, 1 inside the fan, 0 outside.
      semantic_weight: ``[N]`` float32, QC weight of each slice's label loss.
      center_mm, half_extent_mm: ``[3]`` float32, world mm <-> [-1, 1]^3.
      breath_mm: ``[N]`` float32, breathing state of each frame, mm (0 at exhale); read only by
        a fit with a motion correction (:mod:`inrjax.inr.motion`).
      breath_rate_mm_s: ``[N]`` float32, its time derivative, mm/s (the non-rigid model's hysteresis).
      time_s: ``[N]`` float32, each frame's time from the sweep's first, s (the breathing oracle).
    """

    frames: jnp.ndarray
    labels: jnp.ndarray
    W_T_I: jnp.ndarray
    slice_table: jnp.ndarray
    num_slices: jnp.ndarray
    pixel_table: jnp.ndarray
    num_pixels: jnp.ndarray
    pixel_weight: jnp.ndarray
    semantic_weight: jnp.ndarray
    center_mm: jnp.ndarray
    half_extent_mm: jnp.ndarray
    breath_mm: jnp.ndarray
    breath_rate_mm_s: jnp.ndarray
    time_s: jnp.ndarray

    @property
    def image_shape(self) -> tuple[int, int]:
        return int(self.frames.shape[-2]), int(self.frames.shape[-1])


def fan_boundary_pixels(mask: np.ndarray) -> np.ndarray:
    """``[K, 2]`` ``(u, v)`` of mask pixels on its border (the hull of the mask lies on them)."""
    padded = np.pad(mask, 1)
    interior = padded[:-2, 1:-1] & padded[2:, 1:-1] & padded[1:-1, :-2] & padded[1:-1, 2:]
    v, u = np.nonzero(mask & ~interior)
    return np.stack([u, v], -1)


def bounding_box_mm(W_T_I: np.ndarray, pixel_mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World bounding box ``(lo [3], hi [3])`` in mm of the masked pixels of all frames."""
    uv = fan_boundary_pixels(pixel_mask).astype(np.float64)
    uv1 = np.concatenate([uv, np.zeros((len(uv), 1)), np.ones((len(uv), 1))], 1)
    pts = np.einsum("nij,kj->nki", np.asarray(W_T_I, np.float64), uv1)[..., :3].reshape(-1, 3)
    return pts.min(0), pts.max(0)


def normalisation(lo: np.ndarray, hi: np.ndarray, margin: float = BOX_MARGIN) -> tuple[np.ndarray, np.ndarray]:
    """``(center, half_extent)`` mapping the box (plus ``margin``) onto [-1, 1]^3, per axis."""
    center = 0.5 * (lo + hi)
    # 1 mm floor so a planar sweep (zero extent on one axis) still normalises.
    half = np.maximum(0.5 * (hi - lo), 1.0) * (1.0 + margin)
    return center, half


def breathing_rate(breath_mm: np.ndarray, timestamps: np.ndarray) -> np.ndarray:
    """``[N]`` mm/s, the time derivative of the breathing state ``breath_mm [N]`` (second-order
    differences over ``timestamps [N]``, s); zeros for fewer than two frames."""
    if len(breath_mm) < 2:
        return np.zeros(len(breath_mm), np.float32)
    return np.gradient(np.asarray(breath_mm, np.float64), np.asarray(timestamps, np.float64)).astype(np.float32)


def make_fit_data(
    sweep: Sweep,
    train_mask: np.ndarray | None = None,
    semantic_weight: np.ndarray | None = None,
    pixel_mask: np.ndarray | None = None,
    normalise_by: tuple[np.ndarray, np.ndarray] | None = None,
    breath_mm: np.ndarray | None = None,
) -> FitData:
    """Pack a sweep for fitting.

    Args:
      sweep: the sweep (validated by the caller).
      train_mask: ``[N]`` bool, slices that train (e.g. exhale frames); default ``sweep.valid``.
      semantic_weight: ``[N]`` float, per-slice label-loss weight (QC); default 1.
      pixel_mask: ``[H, W]`` bool, pixels that carry data; default the probe's fan.
      normalise_by: ``(center, half_extent)``; default from the training slices' bounding box.
      breath_mm: ``[N]`` breathing state per frame, mm (motion model); default 0.
    """
    n = sweep.num_frames
    train_mask = np.asarray(sweep.valid if train_mask is None else train_mask, bool) & sweep.valid
    if not train_mask.any():
        raise ValueError("make_fit_data: no slice is selected for training")
    semantic_weight = np.ones(n, np.float32) if semantic_weight is None else np.asarray(semantic_weight, np.float32)
    if semantic_weight.shape != (n,):
        raise ValueError(f"make_fit_data: semantic_weight shape {semantic_weight.shape}, expected ({n},)")
    pixel_mask = calibration.data_mask(sweep) if pixel_mask is None else np.asarray(pixel_mask, bool)
    h, w = sweep.image_shape
    if pixel_mask.shape != (h, w):
        raise ValueError(f"make_fit_data: pixel_mask shape {pixel_mask.shape}, expected {(h, w)}")
    breath_mm = np.zeros(n, np.float32) if breath_mm is None else np.asarray(breath_mm, np.float32)
    if breath_mm.shape != (n,) or not np.isfinite(breath_mm).all():
        raise ValueError(f"make_fit_data: breath_mm must be [{n}] finite mm, got shape {breath_mm.shape}")
    if normalise_by is None:
        normalise_by = normalisation(*bounding_box_mm(sweep.W_T_I[train_mask], pixel_mask))
    slices = np.flatnonzero(train_mask)
    slice_table = np.zeros(n, np.int32)
    slice_table[: len(slices)] = slices
    flat = np.flatnonzero(pixel_mask.reshape(-1))
    pixel_table = np.zeros(h * w, np.int32)
    pixel_table[: len(flat)] = flat
    return FitData(
        frames=jnp.asarray(sweep.frames, jnp.float32),
        labels=jnp.asarray(sweep.labels, jnp.int32),
        W_T_I=jnp.asarray(sweep.W_T_I, jnp.float32),
        slice_table=jnp.asarray(slice_table),
        num_slices=jnp.asarray(len(slices), jnp.int32),
        pixel_table=jnp.asarray(pixel_table),
        num_pixels=jnp.asarray(len(flat), jnp.int32),
        pixel_weight=jnp.asarray(pixel_mask.reshape(-1), jnp.float32),
        semantic_weight=jnp.asarray(semantic_weight),
        center_mm=jnp.asarray(normalise_by[0], jnp.float32),
        half_extent_mm=jnp.asarray(normalise_by[1], jnp.float32),
        breath_mm=jnp.asarray(breath_mm),
        breath_rate_mm_s=jnp.asarray(breathing_rate(breath_mm, sweep.timestamps)),
        time_s=jnp.asarray(sweep.timestamps - sweep.timestamps[0], jnp.float32),
    )


def pad_fit_data(data: FitData, num_frames: int) -> FitData:
    """Zero-pad ``data`` to ``num_frames`` slices (identity poses, weight 0, not in the table)."""
    n = data.frames.shape[0]
    if num_frames < n:
        raise ValueError(f"pad_fit_data: cannot pad {n} frames down to {num_frames}")
    k = num_frames - n
    pad = lambda a, v=0: jnp.concatenate([a, jnp.full((k,) + a.shape[1:], v, a.dtype)])  # noqa: E731
    eye = jnp.broadcast_to(jnp.eye(4, dtype=data.W_T_I.dtype), (k, 4, 4))
    return data.replace(
        frames=pad(data.frames), labels=pad(data.labels),
        W_T_I=jnp.concatenate([data.W_T_I, eye]), slice_table=pad(data.slice_table),
        semantic_weight=pad(data.semantic_weight), breath_mm=pad(data.breath_mm),
        breath_rate_mm_s=pad(data.breath_rate_mm_s), time_s=pad(data.time_s),
    )


def stack_fit_data(datas: list[FitData]) -> FitData:
    """Stack sweeps (same image shape) into a cohort ``FitData`` with a leading volunteer axis."""
    shapes = {d.image_shape for d in datas}
    if len(shapes) != 1:
        raise ValueError(f"stack_fit_data: sweeps have different image shapes {sorted(shapes)}")
    n = max(d.frames.shape[0] for d in datas)
    padded = [pad_fit_data(d, n) for d in datas]
    return jax.tree.map(lambda *xs: jnp.stack(xs), *padded)
