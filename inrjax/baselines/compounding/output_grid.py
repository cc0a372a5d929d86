"""The output grid of a reconstruction: PLUS's ``OutputOrigin``/``OutputExtent``, set or fitted.

:func:`auto_grid` is the grid PLUS uses; when the options leave it open it is fitted to
the sweep (:func:`plus_output_grid`) as follows.

Follows ``vtkIGSIOVolumeReconstructor::AddImageToExtent`` and ``SetOutputExtentFromFrameList``
(IGSIO ``Source/VolumeReconstruction/vtkIGSIOVolumeReconstructor.cxx`` at 80beeb26 and 4b18f3f0;
the same code is PlusLib's ``vtkPlusVolumeReconstructor.cxx`` at 45425968; the older
``vtkVolumeReconstructor.cxx``, before PlusLib PR #362 of 2018, has the legacy rounding):

1. ``AddImageToExtent``: for each frame whose ImageToReference status is OK, the corners
   ``(minX, minY), (minX, maxY), (maxX, minY), (maxX, maxY)`` with ``minX, maxX = 0, W - 1``
   and ``minY, maxY = 0, H - 1``; with a clip rectangle (both sizes > 0)
   ``minX = max(minX, originX)``, ``maxX = min(maxX, originX + sizeX)``, same in y. They are
   mapped by ``vtkMatrix4x4::MultiplyPoint`` and the axis-wise min/max kept. No version reads
   the fan parameters (``FanAnglesDeg``, ``FanOriginPixel``, ``FanRadiusStart/StopPixel`` only
   mask pixels when pasting), so a fan never changes the grid.
2. ``rule="current"`` (``SetOutputExtentFromFrameList`` at those commits):
   ``origin[d] = std::floor(min[d] / spacing[d]) * spacing[d]`` and
   ``outputExtent[2d+1] = int(std::ceil((max[d] - origin[d]) / spacing[d]))``.
   ``rule="legacy"`` (older ``vtkVolumeReconstructor``): ``origin = min``,
   ``outputExtent[2d+1] = int((max[d] - min[d]) / spacing[d])`` (C truncation).
   Either way the extent starts at 0 and ``dims = outputExtent[2d+1] + 1``.

Measured, not in any source read: the reference volumes in ``shared/data/plus`` are one voxel
longer in z than step 1's clamped corners give with truncation (103.85 voxels -> 104, the files
have 105). ``legacy`` matches them by taking the last corner row as
``ClipRectangleOrigin[1] + ClipRectangleSize[1]`` unclamped (616 on a 616-row image); rounding
to nearest with clamped corners would fit them too. IGSIO PRs #38 (2023) and #40 (2024) changed
step 2 again; their merged code was not available, so ``current`` is the code quoted above.
"""

from __future__ import annotations

import math
from typing import Literal, Sequence

import numpy as np

from inrjax.baselines.compounding.options import CompoundingOptions
from inrjax.grid import Grid

ExtentRule = Literal["legacy", "current"]


def frame_corners(
    image_shape: tuple[int, int],
    clip_origin: Sequence[int] = (0, 0),
    clip_size: Sequence[int] = (0, 0),
    rule: ExtentRule = "current",
) -> np.ndarray:
    """``[4, 2]`` pixel ``(x, y)`` corners PLUS's ``AddImageToExtent`` maps, in its order
    ``(minX, minY), (minX, maxY), (maxX, minY), (maxX, maxY)``.

    Args:
      image_shape: ``(H, W)`` pixels. clip_origin, clip_size: ``ClipRectangleOrigin``/``Size``
        (pixels; a size <= 0 means no clip rectangle).
    """
    h, w = image_shape
    min_x, max_x, min_y, max_y = 0.0, float(w - 1), 0.0, float(h - 1)
    if clip_size[0] > 0 and clip_size[1] > 0:
        (cx, cy), (sw, sh) = clip_origin, clip_size
        min_x, max_x = max(min_x, float(cx)), min(max_x, float(cx + sw))
        min_y, max_y = max(min_y, float(cy)), min(max_y, float(cy + sh))
        if rule == "legacy":
            max_y = float(cy + sh)  # measured on the reference volumes (module docstring)
    return np.array([[min_x, min_y], [min_x, max_y], [max_x, min_y], [max_x, max_y]])


def reference_bounds(W_T_I: np.ndarray, valid: np.ndarray, corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Axis-wise ``(min [3], max [3])`` mm of ``corners [4, 2]`` over the valid frames.

    Args:
      W_T_I: ``[N, 4, 4]`` image pixel -> reference mm. valid: ``[N]`` bool.
    Raises:
      ValueError: no valid frame (PLUS: "Automatic volume extent computation failed").
    """
    T = np.asarray(W_T_I, np.float64)[np.asarray(valid, bool)]
    if T.shape[0] == 0:
        raise ValueError("automatic output extent: no valid frame to fit the extent to")
    x, y = corners[:, 0][None, :], corners[:, 1][None, :]
    # vtkMatrix4x4::MultiplyPoint's summation order, point (x, y, 0, 1)
    pts = np.stack([T[:, i, 0:1] * x + T[:, i, 1:2] * y + T[:, i, 2:3] * 0.0 + T[:, i, 3:4] for i in range(3)], -1)
    pts = pts.reshape(-1, 3)
    return pts.min(axis=0), pts.max(axis=0)


def plus_output_grid(
    W_T_I: np.ndarray,
    valid: np.ndarray,
    image_shape: tuple[int, int],
    spacing: Sequence[float],
    clip_origin: Sequence[int] = (0, 0),
    clip_size: Sequence[int] = (0, 0),
    rule: ExtentRule = "current",
) -> tuple[tuple[float, float, float], tuple[int, int, int]]:
    """PLUS's fitted grid: ``(origin (x, y, z) mm of voxel 0, dims (nx, ny, nz))``.

    Args:
      W_T_I: ``[N, 4, 4]`` image pixel -> reference mm. valid: ``[N]`` bool.
      image_shape: ``(H, W)`` pixels. spacing: ``OutputSpacing`` mm.
      clip_origin, clip_size: ``ClipRectangleOrigin``/``ClipRectangleSize`` pixels.
      rule: ``"legacy"`` or ``"current"`` (module docstring).
    """
    if rule not in ("legacy", "current"):
        raise ValueError(f"extent rule must be 'legacy' or 'current', got {rule!r}")
    lo, hi = reference_bounds(W_T_I, valid, frame_corners(image_shape, clip_origin, clip_size, rule))
    origin, dims = [], []
    for d in range(3):
        s, mn, mx = float(spacing[d]), float(lo[d]), float(hi[d])
        if rule == "legacy":
            origin.append(mn)
            dims.append(int((mx - mn) / s) + 1)
        else:
            o = math.floor(mn / s) * s
            origin.append(o)
            dims.append(int(math.ceil((mx - o) / s)) + 1)
    return (origin[0], origin[1], origin[2]), (dims[0], dims[1], dims[2])


def auto_grid(
    W_T_I: np.ndarray, valid: np.ndarray, image_shape: tuple[int, int], opts: CompoundingOptions
) -> Grid:
    """The output grid PLUS would use (``OutputOrigin``/``OutputExtent`` if set, else fitted).

    Fitted by :func:`plus_output_grid` (PLUS's
    ``SetOutputExtentFromFrameList``): bounding box of the clipped image corners of the valid
    frames; the fan mask does not enter. ``extent_rule="legacy"``: origin = box minimum,
    ``dims = trunc(size / spacing) + 1`` (the build of the reference volumes in
    ``shared/data/plus``, grid checked against them); ``"current"``: origin floored to a
    multiple of the spacing, ``dims = ceil((max - origin) / spacing) + 1``.

    Args:
      W_T_I: ``[N, 4, 4]`` image pixel -> world mm. valid: ``[N]`` bool.
      image_shape: ``(H, W)`` pixels.
    """
    spacing = tuple(float(s) for s in opts.output_spacing)
    if opts.output_origin is not None and opts.output_extent is not None:
        e = opts.output_extent
        # A nonzero extent start shifts voxel 0; store the grid from its first voxel.
        origin = tuple(o + e[2 * a] * s for a, (o, s) in enumerate(zip(opts.output_origin, spacing)))
        shape = tuple(e[2 * a + 1] - e[2 * a] + 1 for a in range(3))
        return Grid(origin_mm=origin, spacing_mm=spacing, shape=shape)
    origin, dims = plus_output_grid(
        W_T_I, valid, image_shape, spacing, opts.clip_rectangle_origin, opts.clip_rectangle_size, opts.extent_rule
    )
    return Grid(origin_mm=origin, spacing_mm=spacing, shape=dims)
