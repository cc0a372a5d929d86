"""Conventional freehand compounding: PLUS's volume reconstructor, vectorised in numpy.

Reimplements PLUS's ``vtkPlusPasteSliceIntoVolume`` (optimised path) and
``vtkPlusFillHolesInVolume`` so that a reconstruction reproduces PLUS's own output
(regression volumes in ``shared/data/plus``). Semantics copied from PLUS:

- Grid: voxel index ``(i, j, k)`` is centred at ``origin + (i, j, k) * spacing`` (VTK/ITK
  convention). The automatic grid is PLUS's, from the bounding box of the clipped image
  corners of every valid frame (:mod:`inrjax.baselines.plus_extent`).
- Pixel -> voxel index: ``M = inv(T(origin) S(spacing)) @ ImageToReference`` (image spacing 1).
  With ``Optimization=FULL`` PLUS evaluates it in 18.14 fixed point: every matrix element
  is rounded to a multiple of 2^-14 and ``M @ (x, y, 0, 1)`` is then exact integer maths.
  We emulate this bit for bit (``fixed_point=True``); otherwise float64.
- Nearest neighbour: voxel ``round(p)`` (ties up). Linear: "reverse trilinear" splat to the
  8 voxels around ``p`` with trilinear weights (fixed-point products), only when all 8 lie
  inside the grid. MAXIMUM / LATEST with LINEAR only touch corners of weight >= 0.125.
- MEAN on uint8 frames is PLUS's running integer mean in processing order (frame, row,
  column): ``out = (256 in + acc out) // (acc + 256)`` (NN) with accumulation ``acc`` in
  units of 1/256 pixel, saturating at 255 pixels; LINEAR uses PLUS's fixed-point weights.
  On float frames MEAN is the exact (weighted) mean instead.
- Output: same dtype as the frames (uint8 here), 0 = never written. The accumulation buffer
  (uint16) is returned too; hole filling fills voxels whose accumulation is 0, from the
  un-filled volume, trying the configured elements in order (STICK, GAUSSIAN,
  GAUSSIAN_ACCUMULATION, DISTANCE_WEIGHT_INVERSE, NEAREST_NEIGHBOR).

Everything is hand-written on purpose: no library reproduces PLUS's rounding, clipping and
accumulation rules, and matching its regression volumes needs exactly those.
Arrays are ``[nz, ny, nx]`` (the order of ``SimpleITK.GetArrayFromImage``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Literal, Sequence

import numpy as np

from inrjax.baselines.plus_extent import plus_output_grid

Interpolation = Literal["NEAREST_NEIGHBOR", "LINEAR"]
CompoundingMode = Literal["MEAN", "MAXIMUM", "LATEST"]

FIXED_BITS = 14  # PLUS's `fixed` type: 14 fractional bits
FIXED_ONE = 1 << FIXED_BITS
FIXED_HALF = 1 << (FIXED_BITS - 1)
ACC_UNIT = 256  # PLUS ACCUMULATION_MULTIPLIER: one whole pixel in the accumulation buffer
ACC_MAX = 65535  # PLUS ACCUMULATION_MAXIMUM (uint16)
ACC_THRESHOLD = 65279  # PLUS ACCUMULATION_THRESHOLD = ACC_MAX - ACC_UNIT
# PLUS's fast floor/round (from vtkImageReslice) add 2^-17 so values a hair below an
# integer round up; only matters for the float64 (non-FULL) path.
PLUS_FLOOR_TOL = 7.62939453125e-06
MIN_CORNER_WEIGHT = 0.125  # PLUS: MAXIMUM/LATEST splat only to corners with weight >= 1/8


@dataclasses.dataclass(frozen=True)
class HoleFillingElement:
    """One ``HoleFillingElement`` of PLUS (units: voxels).

    Attributes:
      kind: ``STICK``, ``GAUSSIAN``, ``GAUSSIAN_ACCUMULATION``, ``DISTANCE_WEIGHT_INVERSE``
        or ``NEAREST_NEIGHBOR``.
      size: kernel edge length (odd), for the kernel kinds.
      stdev: Gaussian standard deviation, voxels.
      min_ratio: fraction of known voxels in the kernel that must be exceeded.
      stick_length_limit: STICK: longest stick (hole + both ends), voxels.
      num_sticks: STICK: number of best sticks averaged.
    """

    kind: str
    size: int = 3
    stdev: float = 1.0
    min_ratio: float = 0.0
    stick_length_limit: int = 9
    num_sticks: int = 1

    @classmethod
    def gaussian_mm(cls, spacing_mm: float, half_width_mm: float = 2.0, stdev_mm: float = 1.0,
                    min_ratio: float = 0.1) -> "HoleFillingElement":
        """A ``GAUSSIAN`` element sized in mm, so the same gaps fill at any output spacing
        (PLUS sizes its kernels in voxels). At 1 mm spacing: size 5, stdev 1 voxel."""
        if not spacing_mm > 0:
            raise ValueError(f"spacing_mm must be positive, got {spacing_mm}")
        return cls(kind="GAUSSIAN", size=2 * max(1, int(round(half_width_mm / spacing_mm))) + 1,
                   stdev=stdev_mm / spacing_mm, min_ratio=min_ratio)


@dataclasses.dataclass(frozen=True)
class CompoundingOptions:
    """PLUS ``VolumeReconstruction`` settings (lengths in mm; clip and fan in image pixels).

    ``output_origin``/``output_extent`` None: the grid is fitted to the sweep.
    ``clip_rectangle_size`` (0, 0): no clip rectangle. ``fan_angles_deg`` (0, 0): no fan mask.
    ``fixed_point``: emulate PLUS's ``Optimization=FULL`` fixed-point arithmetic.
    ``extent_rule``: how the automatic grid is sized (see :func:`auto_grid`).
    """

    output_spacing: tuple[float, float, float] = (1.0, 1.0, 1.0)
    output_origin: tuple[float, float, float] | None = None
    output_extent: tuple[int, int, int, int, int, int] | None = None
    clip_rectangle_origin: tuple[int, int] = (0, 0)
    clip_rectangle_size: tuple[int, int] = (0, 0)
    fan_angles_deg: tuple[float, float] = (0.0, 0.0)
    fan_origin_px: tuple[float, float] = (0.0, 0.0)
    fan_radius_start_px: float = 0.0
    fan_radius_stop_px: float = 500.0
    interpolation: Interpolation = "NEAREST_NEIGHBOR"
    compounding: CompoundingMode = "MEAN"
    fill_holes: bool = False
    hole_filling: tuple[HoleFillingElement, ...] = ()
    pixel_rejection_threshold: float | None = None
    fixed_point: bool = True
    skip_interval: int = 1
    extent_rule: Literal["legacy", "current"] = "legacy"

    @classmethod
    def from_plus(
        cls, attrs: dict[str, str], hole_filling: Sequence[dict[str, str]] = ()
    ) -> "CompoundingOptions":
        """Options from the attributes of a PLUS ``VolumeReconstruction`` element (and its
        ``HoleFillingElement`` attributes), deprecated names included."""

        def vec(*names: str, n: int, conv=float, default=None):
            for name in names:
                if name in attrs:
                    vals = [conv(float(v)) for v in attrs[name].split()]
                    if len(vals) != n:
                        raise ValueError(f"VolumeReconstruction {name}: expected {n} values, got {attrs[name]!r}")
                    return tuple(vals)
            return default

        def scalar(*names: str, default):
            for name in names:
                if name in attrs:
                    return float(attrs[name])
            return default

        if "OutputSpacing" not in attrs:
            raise ValueError("VolumeReconstruction: OutputSpacing is required")
        if attrs.get("EnableFanAnglesAutoDetect", "FALSE").upper() == "TRUE":
            raise ValueError("VolumeReconstruction: EnableFanAnglesAutoDetect is not supported")
        mode = attrs.get("CompoundingMode")
        if mode is None:  # deprecated spellings, resolved as PLUS does
            if attrs.get("Calculation", "").upper() == "MAXIMUM":
                mode = "MAXIMUM"
            elif attrs.get("Compounding", "ON").upper() == "OFF":
                mode = "LATEST"
            else:
                mode = "MEAN"
        mode = mode.upper()
        if mode not in ("MEAN", "MAXIMUM", "LATEST"):
            raise ValueError(f"VolumeReconstruction CompoundingMode {mode!r} is not supported")
        interp = attrs.get("Interpolation", "NEAREST_NEIGHBOR").upper()
        if interp not in ("NEAREST_NEIGHBOR", "LINEAR"):
            raise ValueError(f"VolumeReconstruction Interpolation {interp!r} is not supported")
        elements = []
        for h in hole_filling:
            kind = h.get("Type", "").upper()
            if kind not in ("STICK", "GAUSSIAN", "GAUSSIAN_ACCUMULATION", "DISTANCE_WEIGHT_INVERSE", "NEAREST_NEIGHBOR"):
                raise ValueError(f"HoleFillingElement Type {h.get('Type')!r} is not supported")
            elements.append(
                HoleFillingElement(
                    kind=kind,
                    size=int(h.get("Size", 3)),
                    stdev=float(h.get("Stdev", 1.0)),
                    min_ratio=float(h.get("MinimumKnownVoxelsRatio", 0.0)),
                    stick_length_limit=int(h.get("StickLengthLimit", 9)),
                    num_sticks=int(h.get("NumberOfSticksToUse", 1)),
                )
            )
        rej = attrs.get("PixelRejectionThreshold")
        return cls(
            output_spacing=vec("OutputSpacing", n=3),
            output_origin=vec("OutputOrigin", n=3),
            output_extent=vec("OutputExtent", n=6, conv=int),
            clip_rectangle_origin=vec("ClipRectangleOrigin", n=2, conv=int, default=(0, 0)),
            clip_rectangle_size=vec("ClipRectangleSize", n=2, conv=int, default=(0, 0)),
            fan_angles_deg=vec("FanAnglesDeg", "FanAngles", n=2, default=(0.0, 0.0)),
            fan_origin_px=vec("FanOriginPixel", "FanOrigin", n=2, default=(0.0, 0.0)),
            fan_radius_start_px=scalar("FanRadiusStartPixel", default=0.0),
            fan_radius_stop_px=scalar("FanRadiusStopPixel", "FanDepth", default=500.0),
            interpolation=interp,
            compounding=mode,
            fill_holes=attrs.get("FillHoles", "OFF").upper() == "ON",
            hole_filling=tuple(elements),
            pixel_rejection_threshold=None if rej is None else float(rej),
            fixed_point=attrs.get("Optimization", "FULL").upper() == "FULL",
            skip_interval=max(1, int(attrs.get("SkipInterval", 1))),
        )


@dataclasses.dataclass(frozen=True)
class Grid:
    """A voxel grid: voxel ``(i, j, k)`` (x, y, z) is centred at ``origin + (i, j, k) * spacing``.

    Attributes:
      origin: ``(x, y, z)`` mm, centre of voxel (0, 0, 0).
      spacing: ``(sx, sy, sz)`` mm.
      shape: ``(nx, ny, nz)`` voxels (arrays are stored ``[nz, ny, nx]``).
    """

    origin: tuple[float, float, float]
    spacing: tuple[float, float, float]
    shape: tuple[int, int, int]

    @property
    def array_shape(self) -> tuple[int, int, int]:
        return self.shape[2], self.shape[1], self.shape[0]

    def index_T_world(self) -> np.ndarray:
        """``[4, 4]``: world mm -> continuous voxel index (PLUS's ``VolumePixFromRef``)."""
        A = np.diag([*self.spacing, 1.0])
        A[:3, 3] = self.origin
        return np.linalg.inv(A)


@dataclasses.dataclass
class CompoundedVolume:
    """Result of :func:`compound`.

    Attributes:
      volume: ``[nz, ny, nx]``, dtype of the frames (uint8 grey levels, or float32), 0 = empty.
      accumulation: ``[nz, ny, nx]`` uint16, PLUS accumulation buffer (256 = one pixel), before hole filling.
      grid: the voxel grid.
    """

    volume: np.ndarray
    accumulation: np.ndarray
    grid: Grid


# ----------------------------------------------------------------------------- grid


def _clip_bounds(image_shape: tuple[int, int], opts: CompoundingOptions) -> tuple[int, int, int, int]:
    """PLUS ``GetClipExtent`` with image origin 0 and spacing 1: ``(x0, x1, y0, y1)`` inclusive."""
    h, w = image_shape
    (cx, cy), (sw, sh) = opts.clip_rectangle_origin, opts.clip_rectangle_size
    if sw <= 0 or sh <= 0:  # PLUS then uses origin = extent min, size = extent max
        cx, cy, sw, sh = 0, 0, w - 1, h - 1
    x0, x1 = sorted((math.ceil(cx), math.floor(cx + sw)))
    y0, y1 = sorted((math.ceil(cy), math.floor(cy + sh)))
    x0, x1, y0, y1 = max(x0, 0), min(x1, w - 1), max(y0, 0), min(y1, h - 1)
    if x0 > x1:
        x0, x1 = 0, -1
    if y0 > y1:
        y0, y1 = 0, -1
    return x0, x1, y0, y1


def auto_grid(
    W_T_I: np.ndarray, valid: np.ndarray, image_shape: tuple[int, int], opts: CompoundingOptions
) -> Grid:
    """The output grid PLUS would use (``OutputOrigin``/``OutputExtent`` if set, else fitted).

    Fitted by :func:`inrjax.baselines.plus_extent.plus_output_grid` (PLUS's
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
        return Grid(origin, spacing, tuple(e[2 * a + 1] - e[2 * a] + 1 for a in range(3)))
    origin, dims = plus_output_grid(
        W_T_I, valid, image_shape, spacing, opts.clip_rectangle_origin, opts.clip_rectangle_size, opts.extent_rule
    )
    return Grid(origin, spacing, dims)


# ----------------------------------------------------------------------------- masks


def _plus_floor(x: np.ndarray) -> np.ndarray:
    return np.floor(np.asarray(x, np.float64) + PLUS_FLOOR_TOL).astype(np.int64)


def pixel_mask(image_shape: tuple[int, int], opts: CompoundingOptions) -> np.ndarray:
    """``[H, W]`` bool: pixels PLUS pastes, from the clip rectangle and the fan mask.

    Per row (PLUS ``vtkOptimizedInsertSlice``): fan lines ``x = tan(angle) * (y - y0) + x0``
    (1 pixel inside), the stop radius and (skipping the middle) the start radius, all in
    pixels around ``fan_origin_px``, intersected with the clip rectangle.
    """
    h, w = image_shape
    x0c, x1c, y0c, y1c = _clip_bounds(image_shape, opts)
    ys = np.arange(h)
    start = np.zeros(h, np.int64)
    end = np.full(h, w - 1, np.int64)
    skip = np.zeros(h, bool)
    s0 = np.zeros(h, np.int64)
    s1 = np.full(h, -1, np.int64)
    tl, tr = (math.tan(math.radians(a)) for a in opts.fan_angles_deg)
    if tl > tr:
        tl, tr = tr, tl
    if tl != 0 or tr != 0:
        fx, fy = opts.fan_origin_px
        y = ys - fy
        start = np.maximum(start, -_plus_floor(-(tl * y + fx + 1)))
        end = np.minimum(end, _plus_floor(tr * y + fx - 1))
        d2 = y * y
        stop = opts.fan_radius_stop_px**2 - d2
        outside = stop < 0
        dx = np.sqrt(np.maximum(stop, 0.0))
        start = np.where(outside, 0, np.maximum(start, -_plus_floor(-(fx - dx + 1))))
        end = np.where(outside, -1, np.minimum(end, _plus_floor(fx + dx - 1)))
        st = opts.fan_radius_start_px**2 - d2
        skip = (st > 0) & ~outside
        ds = np.sqrt(np.maximum(st, 0.0))
        s0 = np.where(skip, -_plus_floor(-(fx - ds + 1)), s0)
        s1 = np.where(skip, _plus_floor(fx + ds - 1), s1)
    start = np.maximum(start, x0c)
    end = np.minimum(end, x1c)
    empty = (start > end) | (ys < y0c) | (ys > y1c)
    start = np.where(empty, 0, start)
    end = np.where(empty, -1, end)
    # PLUS: a skipped middle that overlaps one side only just shortens the segment.
    left = skip & (s0 < start)
    start = np.where(left & (start < s1 + 1), s1 + 1, start)
    end = np.where(left & (end < start), start - 1, end)
    right = skip & ~left & (s1 > end)
    end = np.where(right & (end > s0 - 1), s0 - 1, end)
    end = np.where(right & (end < start), start - 1, end)
    skip = skip & ~left & ~right
    x = np.arange(w)[None, :]
    mask = (x >= start[:, None]) & (x <= end[:, None])
    mask &= ~(skip[:, None] & (x >= s0[:, None]) & (x <= s1[:, None]))
    return mask


# ----------------------------------------------------------------------------- pasting


def _first_per_group(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unique keys and the index of each key's first occurrence (in array order)."""
    uniq, first = np.unique(keys, return_index=True)
    return uniq, first


def _run_sequential(idx, vals, wts, out, acc, step) -> None:
    """Apply ``step(out, acc, v, w) -> (out, acc)`` to each voxel's contributions in order.

    Vectorised over voxels: contributions are stably grouped by voxel, then the k-th
    contribution of every voxel is applied at once, k = 0, 1, ... (a loop over ranks,
    not pixels). ``out``/``acc`` are flat int64 views updated in place.
    """
    if idx.size == 0:
        return
    order = np.argsort(idx, kind="stable")
    s_idx = idx[order]
    starts = np.flatnonzero(np.r_[True, s_idx[1:] != s_idx[:-1]])
    counts = np.diff(np.r_[starts, s_idx.size])
    vox = s_idx[starts]
    o, a = out[vox].copy(), acc[vox].copy()
    sv = vals[order]
    sw = None if wts is None else wts[order]
    active = np.arange(starts.size)
    for k in range(int(counts.max())):
        active = active[counts[active] > k]
        pos = starts[active] + k
        o[active], a[active] = step(o[active], a[active], sv[pos], None if sw is None else sw[pos])
    out[vox] = o
    acc[vox] = a


def _nn_mean_step(o, a, v, _w):
    """PLUS NN MEAN on integers: truncating running mean; recursive 255/256 filter once saturated."""
    ok = a <= ACC_THRESHOLD
    newa = a + ACC_UNIT
    mean = (v * ACC_UNIT + o * a) // np.where(ok, newa, 1)
    sat = (0.99609375 * v + 0.00390625 * o).astype(np.int64)  # PLUS's (T) cast truncates
    return np.where(ok, mean, sat), np.where(ok, np.minimum(newa, ACC_MAX), a)


def _ln_mean_step(o, a, v, w):
    """PLUS LINEAR MEAN in 18.14 fixed point (weights ``w`` are fixed-point integers)."""
    r = a * (FIXED_ONE // ACC_UNIT)  # fixed(acc / 256)
    den = w + r
    q = np.rint((w * v + r * o) / den * FIXED_ONE).astype(np.int64)  # fixed / fixed -> fixed
    new_o = (q + FIXED_HALF) >> FIXED_BITS
    new_a = den * ACC_UNIT  # still fixed point
    acc = np.where(new_a >= ACC_MAX * FIXED_ONE, ACC_MAX, (new_a + FIXED_HALF) >> FIXED_BITS)
    return new_o, acc


def _corner_weights(p: np.ndarray, fixed_point: bool, shape_xyz) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Trilinear splat of points ``p [3, K]`` (voxel index units; fixed ints or float).

    Returns ``(flat voxel index [8, K], weight [8, K], inside [K])`` in PLUS's corner order
    (j = 0..7: x0y0z0, x0y0z1, x0y1z0, x0y1z1, x1y0z0, ...); weights are fixed-point ints
    (1.0 = 2^14) or floats.
    """
    if fixed_point:
        lo = p >> FIXED_BITS
        f = p - (lo << FIXED_BITS)
        r = FIXED_ONE - f

        def mul(x, y):  # PLUS fixed::fast_multiply
            return (x * y + FIXED_HALF) >> FIXED_BITS
    else:
        lo = np.floor(p + PLUS_FLOOR_TOL).astype(np.int64)
        f = p - lo
        r = 1.0 - f
        mul = np.multiply
    hi = lo + (f != 0)
    n = np.asarray(shape_xyz, np.int64)[:, None]
    inside = ((lo >= 0) & (hi <= n - 1)).all(axis=0)
    rx, ry, rz = r
    fx, fy, fz = f
    yz = (mul(ry, rz), mul(ry, fz), mul(fy, rz), mul(fy, fz))
    w = np.stack([mul(rx, t) for t in yz] + [mul(fx, t) for t in yz])
    nx, ny = int(shape_xyz[0]), int(shape_xyz[1])
    xs = (lo[0], lo[0], lo[0], lo[0], hi[0], hi[0], hi[0], hi[0])
    ys = (lo[1], lo[1], hi[1], hi[1]) * 2
    zs = (lo[2], hi[2]) * 4
    idx = np.stack([(z * ny + y) * nx + x for x, y, z in zip(xs, ys, zs)])
    return idx, w, inside


def compound(
    frames: np.ndarray,
    W_T_I: np.ndarray,
    valid: np.ndarray | None = None,
    options: CompoundingOptions = CompoundingOptions(),
    grid: Grid | None = None,
) -> CompoundedVolume:
    """Reconstruct a volume from tracked frames, as PLUS's volume reconstructor does.

    Args:
      frames: ``[N, H, W]`` uint8 (PLUS integer semantics) or float (exact means).
      W_T_I: ``[N, 4, 4]`` image pixel ``(x, y, 0, 1)`` -> world mm (PLUS ``ImageToReference``).
      valid: ``[N]`` bool; invalid frames are skipped (default: all valid).
      options: reconstruction settings (see :class:`CompoundingOptions`).
      grid: output grid; default :func:`auto_grid`.
    Returns:
      :class:`CompoundedVolume` with the volume in the dtype of ``frames``.
    """
    frames = np.asarray(frames)
    n_frames, h, w = frames.shape
    W_T_I = np.asarray(W_T_I, np.float64)
    valid = np.ones(n_frames, bool) if valid is None else np.asarray(valid, bool)
    use = valid & (np.arange(n_frames) % options.skip_interval == 0)
    grid = grid or auto_grid(W_T_I, use, (h, w), options)
    nx, ny, nz = grid.shape
    integer = np.issubdtype(frames.dtype, np.integer)
    vol = np.zeros(nx * ny * nz, np.int64 if integer else np.float64)
    acc = np.zeros(nx * ny * nz, np.int64)
    wsum = None if integer else np.zeros(nx * ny * nz)
    mask = pixel_mask((h, w), options)
    ys, xs = np.nonzero(mask)  # raster order = PLUS processing order
    fixed = options.fixed_point
    linear = options.interpolation == "LINEAR"
    mode = options.compounding
    min_w = MIN_CORNER_WEIGHT * FIXED_ONE if fixed else MIN_CORNER_WEIGHT
    to_index = grid.index_T_world()
    for i in np.flatnonzero(use):
        M = to_index @ W_T_I[i]
        vals_all = frames[i][ys, xs]
        keep = np.ones(vals_all.shape, bool)
        if options.pixel_rejection_threshold is not None:
            keep = vals_all >= options.pixel_rejection_threshold
        px, py = xs[keep].astype(np.int64), ys[keep].astype(np.int64)
        vals = vals_all[keep].astype(np.int64 if integer else np.float64)
        if fixed:
            Mi = np.rint(M[:3] * FIXED_ONE).astype(np.int64)  # PLUS fixed(double): round half even
            p = Mi[:, 3:4] + py[None] * Mi[:, 1:2] + px[None] * Mi[:, 0:1]
        else:
            p = (M[:3, 3:4] + py[None] * M[:3, 1:2]) + px[None] * M[:3, 0:1]
        if not linear:
            if fixed:
                v = (p + FIXED_HALF) >> FIXED_BITS
            else:
                v = np.floor(p + 0.5 + PLUS_FLOOR_TOL).astype(np.int64)
            inside = ((v >= 0) & (v < np.array([[nx], [ny], [nz]]))).all(axis=0)
            idx = ((v[2] * ny + v[1]) * nx + v[0])[inside]
            val = vals[inside]
            if mode == "MAXIMUM":
                np.maximum.at(vol, idx, val)
                acc[idx] = ACC_UNIT
            elif mode == "LATEST":
                uniq, last = _first_per_group(idx[::-1])
                vol[uniq] = val[::-1][last]
                acc[uniq] = ACC_UNIT
            elif integer:
                _run_sequential(idx, val, None, vol, acc, _nn_mean_step)
            else:
                vol += np.bincount(idx, val, vol.size)
                wsum += np.bincount(idx, None, vol.size)
            continue
        cidx, cw, inside = _corner_weights(p, fixed, grid.shape)
        # contributions in PLUS order: pixel by pixel, corners j = 7 .. 0
        cidx, cw = cidx[::-1, inside].T.reshape(-1), cw[::-1, inside].T.reshape(-1)
        cval = np.repeat(vals[inside], 8)
        if mode in ("MAXIMUM", "LATEST"):
            sel = cw >= min_w
            cidx, cw, cval = cidx[sel], cw[sel], cval[sel]
            if mode == "MAXIMUM":
                frame_max = np.zeros_like(vol)
                np.maximum.at(frame_max, cidx, cval)
                up = cval == frame_max[cidx]
                up &= cval > vol[cidx]  # PLUS replaces only on a strictly larger value
                uniq, first = _first_per_group(cidx[up])
                vol[uniq] = cval[up][first]
                wf = cw[up][first]
            else:
                uniq, last = _first_per_group(cidx[::-1])
                vol[uniq] = cval[::-1][last]
                wf = cw[::-1][last]
            acc[uniq] = (wf * ACC_UNIT + FIXED_HALF) >> FIXED_BITS if fixed else np.rint(wf * ACC_UNIT)
        elif integer and fixed:
            nz_w = cw != 0
            _run_sequential(cidx[nz_w], cval[nz_w], cw[nz_w], vol, acc, _ln_mean_step)
        else:
            wf = cw.astype(np.float64) / (FIXED_ONE if fixed else 1.0)
            vol_w = np.bincount(cidx, wf * cval, vol.size)
            if integer:  # float64 path for non-FULL integer frames: weighted mean, rounded
                vol_w += vol * (acc / ACC_UNIT)
                wtot = acc / ACC_UNIT + np.bincount(cidx, wf, vol.size)
                vol = np.where(wtot > 0, np.floor(vol_w / np.maximum(wtot, 1e-300) + 0.5), vol).astype(np.int64)
                acc = np.minimum(np.rint(wtot * ACC_UNIT), ACC_MAX).astype(np.int64)
            else:
                vol += vol_w
                wsum += np.bincount(cidx, wf, vol.size)
    if not integer and mode == "MEAN":
        hit = wsum > 0
        vol = np.where(hit, vol / np.where(hit, wsum, 1.0), 0.0)
        acc = np.minimum(np.rint(wsum * ACC_UNIT), ACC_MAX).astype(np.int64)
    out_dtype = frames.dtype if integer else np.float32
    volume = vol.reshape(grid.array_shape).astype(out_dtype)
    accumulation = np.minimum(acc, ACC_MAX).astype(np.uint16).reshape(grid.array_shape)
    if options.fill_holes and options.hole_filling:
        volume = fill_holes(volume, accumulation, options.hole_filling)
    return CompoundedVolume(volume, accumulation, grid)


# ----------------------------------------------------------------------------- hole filling

_STICKS = np.array(
    [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [1, 0, 1], [0, 1, 1], [1, -1, 0], [1, 0, -1], [0, 1, -1],
     [1, 1, 1], [-1, 1, 1], [1, -1, 1], [-1, -1, 1]]
)  # PLUS's 13 stick directions (x, y, z), in its order


def _shifted(arr: np.ndarray, d: tuple[int, int, int], fill) -> np.ndarray:
    """``out[z, y, x] = arr[z + dz, y + dy, x + dx]``, ``fill`` outside the array."""
    out = np.full_like(arr, fill)
    src, dst = [], []
    for s, n in zip((d[2], d[1], d[0]), arr.shape):
        src.append(slice(max(s, 0), n + min(s, 0)))
        dst.append(slice(max(-s, 0), n - max(s, 0)))
    out[tuple(dst)] = arr[tuple(src)]
    return out


def _fill_sticks(vol: np.ndarray, known: np.ndarray, el: HoleFillingElement):
    limit = el.stick_length_limit
    values, weights = [], []
    for d in _STICKS:
        d = tuple(int(v) for v in d)
        fwd = np.zeros(vol.shape, np.int64)
        fwd_val = np.zeros(vol.shape, np.float64)
        for j in range(1, limit):  # PLUS: j + 1 <= limit
            k = _shifted(known, (d[0] * j, d[1] * j, d[2] * j), False) & (fwd == 0)
            fwd[k] = j
            fwd_val[k] = _shifted(vol, (d[0] * j, d[1] * j, d[2] * j), 0)[k]
        rvs = np.zeros(vol.shape, np.int64)
        rvs_val = np.zeros(vol.shape, np.float64)
        for j in range(1, limit - 1):  # PLUS: j + fwd + 1 <= limit
            k = _shifted(known, (-d[0] * j, -d[1] * j, -d[2] * j), False) & (rvs == 0) & (fwd > 0) & (j + fwd + 1 <= limit)
            rvs[k] = j
            rvs_val[k] = _shifted(vol, (-d[0] * j, -d[1] * j, -d[2] * j), 0)[k]
        good = (fwd > 0) & (rvs > 0)
        total = (fwd + rvs + 1).astype(np.float64)
        w_fwd = (rvs + 1) / total
        w_rvs = 1.0 - w_fwd
        value = w_rvs * rvs_val + w_fwd * fwd_val
        if np.issubdtype(vol.dtype, np.integer):
            value = np.trunc(value)  # PLUS stores each stick's value as T
        weights.append(np.where(good, 1.0 / (total * math.sqrt(float(np.dot(d, d)))), 0.0))
        values.append(value)
    weights = np.stack(weights)
    values = np.stack(values)
    used = np.zeros(vol.shape, np.int64)
    s_wv = np.zeros(vol.shape)
    s_w = np.zeros(vol.shape)
    for _ in range(el.num_sticks):  # each round takes every stick tied at the best weight
        best = weights.max(axis=0)
        go = (used < el.num_sticks) & (best > 0)
        for i in range(len(_STICKS)):
            take = go & (weights[i] == best)
            s_wv = np.where(take, s_wv + values[i] * weights[i], s_wv)
            s_w = np.where(take, s_w + weights[i], s_w)
            used += take
            weights[i] = np.where(take, 0.0, weights[i])
    ok = s_w != 0
    return np.where(ok, s_wv / np.where(ok, s_w, 1.0), 0.0), ok


def _kernel(el: HoleFillingElement) -> np.ndarray:
    """PLUS's float32 kernel ``[size, size, size]`` (z, y, x) for GAUSSIAN* and DISTANCE_WEIGHT_INVERSE."""
    rng = (el.size - 1) / 2.0
    g = np.arange(el.size, dtype=np.float64) - rng
    zz, yy, xx = np.meshgrid(g, g, g, indexing="ij")
    if el.kind == "DISTANCE_WEIGHT_INVERSE":
        d = np.sqrt((xx * xx + yy * yy + zz * zz).astype(np.float32))
        with np.errstate(divide="ignore"):
            return np.where(d > 0, 1.0 / np.where(d > 0, d, 1), 0.0).astype(np.float32)
    div = np.float32(el.stdev) ** 2 * 2.0
    term = (2 * math.pi) ** 1.5 * float(np.float32(el.stdev)) ** 3
    return (np.float32(1.0) / np.float32(term) * np.exp(-(xx**2 / div + yy**2 / div + zz**2 / div))).astype(np.float32)


def _fill_kernel(vol, known, acc, el: HoleFillingElement):
    from scipy import ndimage  # correlation with zero padding = PLUS's bounds-checked loops

    kn = known.astype(np.float64)
    count = ndimage.correlate(kn, np.ones((el.size,) * 3), mode="constant")
    if el.kind == "NEAREST_NEIGHBOR":
        s_v = np.zeros(vol.shape)
        s_n = np.zeros(vol.shape)
        for r in range(1, (el.size - 1) // 2 + 1):
            box = np.ones((2 * r + 1,) * 3)
            c = ndimage.correlate(kn, box, mode="constant")
            s = ndimage.correlate(vol * kn, box, mode="constant")
            take = (s_n == 0) & (c > 0)
            s_v = np.where(take, s, s_v)
            s_n = np.where(take, c, s_n)
        ok = (s_n > 0) & (s_n / el.size**3 > el.min_ratio)
        return np.where(ok, s_v / np.where(ok, s_n, 1), 0.0), ok
    k = _kernel(el).astype(np.float64)
    wgt = kn * (acc.astype(np.float64) if el.kind == "GAUSSIAN_ACCUMULATION" else 1.0)
    s_w = ndimage.correlate(wgt, k, mode="constant")
    s_v = ndimage.correlate(vol * wgt, k, mode="constant")
    ok = (s_w != 0) & (count / el.size**3 > el.min_ratio)
    return np.where(ok, s_v / np.where(ok, s_w, 1.0), 0.0), ok


def fill_holes(volume: np.ndarray, accumulation: np.ndarray, elements: Sequence[HoleFillingElement]) -> np.ndarray:
    """PLUS ``vtkPlusFillHolesInVolume``: voxels with accumulation 0 get the value of the
    first element that succeeds, computed from the un-filled volume; others are copied.

    Args:
      volume: ``[nz, ny, nx]`` reconstructed volume. accumulation: same shape, uint16.
    Returns:
      the filled volume, same dtype (integer results truncated, as PLUS's ``(T)`` cast).
    """
    known = accumulation != 0
    src = volume.astype(np.float64)
    out = volume.copy()
    todo = ~known
    for el in elements:
        if not todo.any():
            break
        if el.kind == "STICK":
            val, ok = _fill_sticks(src, known, el)
        else:
            val, ok = _fill_kernel(src, known, accumulation, el)
        take = todo & ok
        if np.issubdtype(volume.dtype, np.integer):
            val = np.trunc(val)
        out[take] = val[take].astype(volume.dtype)
        todo &= ~ok
    out[todo] = 0
    return out


# ----------------------------------------------------------------------------- labels


def compound_labels(
    labels: np.ndarray,
    W_T_I: np.ndarray,
    valid: np.ndarray | None = None,
    options: CompoundingOptions = CompoundingOptions(),
    grid: Grid | None = None,
    num_classes: int = 2,
) -> tuple[np.ndarray, Grid]:
    """Label volume ``[nz, ny, nx]`` int32 from label masks ``[N, H, W]`` (0 = background).

    Each class c >= 1 is compounded as a 0/255 indicator with ``options`` (so MEAN gives the
    class frequency, MAXIMUM the union); background scores 255 minus the class scores, and
    every voxel takes the best-scoring class (0 where nothing was pasted).
    """
    labels = np.asarray(labels)
    W_T_I = np.asarray(W_T_I, np.float64)
    valid = np.ones(labels.shape[0], bool) if valid is None else np.asarray(valid, bool)
    grid = grid or auto_grid(W_T_I, valid, labels.shape[1:], options)
    scores = []
    for c in range(1, num_classes):
        ind = np.where(labels == c, 255, 0).astype(np.uint8)
        scores.append(compound(ind, W_T_I, valid, options, grid).volume.astype(np.float64))
    cls = np.stack(scores)
    bg = 255.0 - cls.sum(axis=0)
    lab = np.where(cls.max(axis=0) > bg, cls.argmax(axis=0) + 1, 0)
    return lab.astype(np.int32), grid


def compound_sweep(sweep: Any, options: CompoundingOptions, grid: Grid | None = None) -> CompoundedVolume:
    """Compound a :class:`~inrjax.types.Sweep`: float frames in [0, 1] go back to uint8 grey
    levels (``metadata['intensity_scale']``, default 255) so PLUS's integer rules apply."""
    scale = float(sweep.metadata.get("intensity_scale", 255.0))
    frames = np.clip(np.rint(np.asarray(sweep.frames, np.float64) * scale), 0, 255).astype(np.uint8)
    return compound(frames, sweep.W_T_I, sweep.valid, options, grid)
