"""Segmentation quality control per slice (paper Sec. II-C).

Per slice the largest connected component of each foreground class is kept
(spurious blobs of the segmenter go). The aorta's radius (equivalent-circle
radius of its component, mm) is then tracked along the sweep with a moving
average over the previous *good* slices; a slice whose radius departs from that
average by more than ``max_rel_change`` is flagged. A flagged slice gets semantic
weight 0 (the cross-entropy term is switched off for it) while its intensity loss
stays. Empty slices (no aorta) are flagged too.

Beyond the paper, the ``centred`` reference also checks position: when the segmenter drops
the aorta but marks a look-alike (the IVC) of the same size, the largest component is the
look-alike and its radius passes; its centroid, far from the neighbouring slices', does not.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from inrjax.data.masks import largest_component


class QCError(ValueError):
    """Bad input to segmentation QC; the message names the field."""


@dataclasses.dataclass(frozen=True)
class QCResult:
    """Outcome of :func:`segmentation_qc`.

    Attributes:
      labels: ``[N, H, W]`` int32 cleaned labels (largest component per class per slice).
      weight: ``[N]`` float32 semantic-loss weight, 1 for good slices, 0 for flagged ones.
      flagged: ``[N]`` bool, ``weight == 0``.
      radius_mm: ``[N]`` equivalent-circle radius of the aorta component, mm (NaN if empty).
      reference_mm: ``[N]`` moving-average radius the slice was compared with, mm.
    """

    labels: np.ndarray
    weight: np.ndarray
    flagged: np.ndarray
    radius_mm: np.ndarray
    reference_mm: np.ndarray


def image_centroids_mm(masks: np.ndarray, pixel_spacing_mm: tuple[float, float]) -> np.ndarray:
    """``[N, 2]`` centroid (column, row) of each ``[N, H, W]`` bool mask in image-plane mm (NaN if empty)."""
    n, h, w = masks.shape
    count = masks.reshape(n, -1).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        col = (masks.sum(axis=1) * np.arange(w)).sum(axis=1) / count
        row = (masks.sum(axis=2) * np.arange(h)).sum(axis=1) / count
    return np.stack([col * pixel_spacing_mm[0], row * pixel_spacing_mm[1]], axis=1)


def clean_labels(labels: np.ndarray, connectivity: int = 2) -> np.ndarray:
    """``[N, H, W]`` int32: per slice and per foreground class, only the largest component."""
    labels = np.asarray(labels)
    out = np.zeros(labels.shape, np.int32)
    for i in range(labels.shape[0]):
        for c in np.unique(labels[i]):
            if c == 0:
                continue
            out[i][largest_component(labels[i] == c, connectivity)] = c
    return out


def segmentation_qc(
    labels: np.ndarray,
    pixel_spacing_mm: tuple[float, float],
    *,
    aorta_class: int = 1,
    max_rel_change: float = 0.25,
    window: int = 5,
    connectivity: int = 2,
    slice_mask: np.ndarray | None = None,
    reference: str = "centred",
    max_shift_rel: float = 0.5,
) -> QCResult:
    """Largest component per slice, radius moving average, flag departures (paper Sec. II-C).

    Args:
      labels: ``[N, H, W]`` int labels, slices in sweep order, 0 = background.
      pixel_spacing_mm: ``(sx, sz)``: mm per column and per row
        (:func:`inrjax.data.calibration.pixel_spacing_mm`).
      aorta_class: class whose radius is tracked.
      max_rel_change: flag a slice if ``|r - r_ref| > max_rel_change * r_ref``.
      window: the moving average runs over this many previous good slices.
      connectivity: 1 (4-) or 2 (8-neighbour) components.
      slice_mask: optional ``[N]`` bool, slices to judge (e.g. the exhale frames); the others
        get weight 0 and do not update the average.
      reference: ``"causal"``: the paper's moving average over the previous ``window`` good
        slices. ``"centred"`` (default): the median radius of the ``window`` present slices
        before and the ``window`` after. The causal average cannot follow real growth: once an
        aneurysm widens faster than ``max_rel_change`` per window, every later slice is flagged
        (seen on simulated AAA sweeps: 36 of 81 exhale slices); a centred median follows
        smooth growth and still rejects a slice that departs from both of its sides.
      max_shift_rel: ``centred`` only: also flag a slice whose aorta centroid (in the image
        plane) lies more than ``max_shift_rel * r_ref`` from the median centroid of the same
        neighbours (0: no position check).
    Returns:
      :class:`QCResult`.
    Raises:
      QCError: wrong shapes, non-positive spacing, or no slice containing the aorta.
    """
    labels = np.asarray(labels)
    if labels.ndim != 3:
        raise QCError(f"labels: expected shape [N, H, W], got {list(labels.shape)}")
    if not np.issubdtype(labels.dtype, np.integer):
        raise QCError(f"labels: dtype must be integer, got {labels.dtype}")
    sx, sz = (float(v) for v in pixel_spacing_mm)
    if not (sx > 0 and sz > 0):
        raise QCError(f"pixel_spacing_mm: must be positive, got {(sx, sz)}")
    if window < 1 or not max_rel_change > 0:
        raise QCError(f"window must be >= 1 and max_rel_change > 0, got {window}, {max_rel_change}")
    n = labels.shape[0]
    judged = np.ones(n, bool) if slice_mask is None else np.asarray(slice_mask, bool)
    if judged.shape != (n,):
        raise QCError(f"slice_mask: expected shape [{n}], got {list(judged.shape)}")

    clean = clean_labels(labels, connectivity)
    area = (clean == aorta_class).reshape(n, -1).sum(axis=1) * (sx * sz)
    radius = np.where(area > 0, np.sqrt(area / np.pi), np.nan)
    present = judged & (area > 0)
    if not present.any():
        raise QCError(f"labels: no judged slice contains class {aorta_class} (the aorta)")

    if reference == "centred":
        idx = np.flatnonzero(present)
        centre = image_centroids_mm(clean == aorta_class, (sx, sz))
        flagged = np.ones(n, bool)
        ref_mm = np.full(n, np.nan)
        for k, i in enumerate(idx):
            nb = np.r_[idx[max(0, k - window):k], idx[k + 1:k + 1 + window]]
            ref_mm[i] = float(np.median(radius[nb])) if len(nb) else radius[i]
            flagged[i] = abs(radius[i] - ref_mm[i]) > max_rel_change * ref_mm[i]
            if max_shift_rel > 0 and len(nb):
                shift = np.linalg.norm(centre[i] - np.median(centre[nb], axis=0))
                flagged[i] |= shift > max_shift_rel * ref_mm[i]
        return QCResult(labels=clean, weight=(~flagged).astype(np.float32), flagged=flagged,
                        radius_mm=radius, reference_mm=ref_mm)
    if reference != "causal":
        raise QCError(f"reference must be 'centred' or 'causal', got {reference!r}")
    # Seed the average with the median of the first `window` present slices, so a bad first
    # slice cannot become the reference; the seed drops out after `window` good slices.
    seed = float(np.median(radius[np.flatnonzero(present)[:window]]))
    history: list[float] = [seed]
    flagged = np.ones(n, bool)
    reference = np.full(n, np.nan)
    for i in range(n):
        ref = float(np.mean(history[-window:]))
        reference[i] = ref
        if present[i] and abs(radius[i] - ref) <= max_rel_change * ref:
            flagged[i] = False
            history.append(float(radius[i]))
    return QCResult(
        labels=clean, weight=(~flagged).astype(np.float32), flagged=flagged,
        radius_mm=radius, reference_mm=reference,
    )
