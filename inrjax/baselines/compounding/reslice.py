"""Compounding as an image predictor: the training frames' intensities compounded (PLUS LINEAR, MEAN), then
resliced at another frame's pose by trilinear interpolation, as a PLUS user reslices a reconstruction.

Scores a held-out frame without ground truth, and the consistency of overlapping frames
(:mod:`inrjax.data.temporal`).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy import ndimage

from inrjax.baselines.compounding.options import CompoundingOptions
from inrjax.baselines.compounding.paste import compound
from inrjax.grid import Grid
from inrjax.types import Sweep

# A resliced pixel counts as covered where at least this (trilinear) fraction of its neighbourhood was pasted.
MIN_COVERAGE = 0.5
# The compounding grid's largest side, voxels (a 0.1 mm pixel over a 70 mm sweep would ask for 700).
MAX_VOXELS_PER_AXIS = 320
# Hole filling reaches a voxel where the Gaussian weight of known voxels around it is at least this.
MIN_FILL_WEIGHT = 0.02


@dataclasses.dataclass(frozen=True)
class CompoundedIntensity:
    """Attributes: volume ``[X, Y, Z]`` float32 mean intensity (0 where empty); known ``[X, Y, Z]`` float32,
    1 where a pixel was pasted; grid: its voxels."""

    volume: np.ndarray
    known: np.ndarray
    grid: Grid


def _mask_world_points(W_T_I: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """``[K, P, 3]`` world mm of the ``P`` pixels of ``mask [H, W]`` in each of ``K`` frames."""
    v, u = np.nonzero(mask)
    uv1 = np.stack([u, v, np.zeros_like(u), np.ones_like(u)], -1).astype(np.float64)
    return np.einsum("kij,pj->kpi", np.asarray(W_T_I, np.float64), uv1)[..., :3]


def compound_intensity(sweep: Sweep, use: np.ndarray, mask: np.ndarray, spacing_mm: float,
                       fill_sigma_mm: float = 0.0, max_voxels_per_axis: int = MAX_VOXELS_PER_AXIS) -> CompoundedIntensity:
    """Compound the frames ``use [N]`` of ``sweep`` (their pixels of ``mask [H, W]``) onto a grid of
    ``spacing_mm`` covering them, coarsened where it would exceed ``max_voxels_per_axis``. Masked-out pixels
    carry no weight: the mask is compounded beside the masked frames and divides them (a normalised mean).

    ``fill_sigma_mm > 0`` fills the voxels between frames as PLUS's ``GAUSSIAN`` hole filling does (the
    Gaussian-weighted mean of the known voxels around), by a separable normalised convolution (scipy):
    PLUS's kernel loop (:mod:`.hole_filling`) is too slow for kernels a few mm wide on a fine grid."""
    rows, cols = np.nonzero(mask.any(1))[0], np.nonzero(mask.any(0))[0]
    box = np.zeros_like(mask)
    box[np.ix_(rows[[0, -1]], cols[[0, -1]])] = True  # the corners of the mask's bounding rectangle
    pts = _mask_world_points(sweep.W_T_I[use], box).reshape(-1, 3)
    spacing_mm = max(spacing_mm, float((pts.max(0) - pts.min(0)).max()) / (max_voxels_per_axis - 3))
    grid = Grid.covering(pts.min(0) - spacing_mm, pts.max(0) + spacing_mm, spacing_mm)
    opts = CompoundingOptions(output_spacing=(spacing_mm,) * 3, interpolation="LINEAR", compounding="MEAN",
                              fixed_point=False)
    m = mask.astype(np.float64)
    vals = compound(np.asarray(sweep.frames, np.float64) * m, sweep.W_T_I, use, opts, grid).volume
    weight = compound(np.broadcast_to(m, sweep.frames.shape), sweep.W_T_I, use, opts, grid).volume
    known = weight > 1e-6
    volume = np.where(known, vals / np.maximum(weight, 1e-6), 0.0)
    if fill_sigma_mm > 0:
        sigma = fill_sigma_mm / spacing_mm
        num = ndimage.gaussian_filter(volume * known, sigma, mode="constant")
        den = ndimage.gaussian_filter(known.astype(np.float64), sigma, mode="constant")
        reach = den > MIN_FILL_WEIGHT
        volume = np.where(known, volume, np.where(reach, num / np.maximum(den, 1e-12), 0.0))
        known = known | reach
    return CompoundedIntensity(grid.xyz_from_zyx(volume.astype(np.float32)),
                               grid.xyz_from_zyx(known.astype(np.float32)), grid)


def reslice(comp: CompoundedIntensity, W_T_I: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The compounded intensity at the pixels of ``mask [H, W]`` of frames posed ``W_T_I [K, 4, 4]``:
    ``(values [K, P], covered [K, P] bool)``, trilinear, normalised by the pasted neighbourhood."""
    pts = _mask_world_points(W_T_I, mask)
    idx = (pts - np.asarray(comp.grid.origin_mm)) / np.asarray(comp.grid.spacing_mm)
    coords = idx.reshape(-1, 3).T
    num = ndimage.map_coordinates(comp.volume * comp.known, coords, order=1, mode="constant", cval=0.0)
    den = ndimage.map_coordinates(comp.known, coords, order=1, mode="constant", cval=0.0)
    covered = den >= MIN_COVERAGE
    values = np.where(covered, num / np.maximum(den, 1e-6), 0.0)
    return values.reshape(pts.shape[:2]).astype(np.float32), covered.reshape(pts.shape[:2])
