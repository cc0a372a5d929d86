"""The settings of a PLUS ``VolumeReconstruction`` element, as :class:`CompoundingOptions`."""

from __future__ import annotations

import dataclasses
from typing import Literal, Sequence

from inrjax.baselines.compounding.hole_filling import HoleFillingElement

Interpolation = Literal["NEAREST_NEIGHBOR", "LINEAR"]
CompoundingMode = Literal["MEAN", "MAXIMUM", "LATEST"]


@dataclasses.dataclass(frozen=True)
class CompoundingOptions:
    """PLUS ``VolumeReconstruction`` settings (lengths in mm; clip and fan in image pixels).

    ``output_origin``/``output_extent`` None: the grid is fitted to the sweep.
    ``clip_rectangle_size`` (0, 0): no clip rectangle. ``fan_angles_deg`` (0, 0): no fan mask.
    ``fixed_point``: emulate PLUS's ``Optimization=FULL`` fixed-point arithmetic.
    ``extent_rule``: how the automatic grid is sized (see
    :func:`inrjax.baselines.compounding.output_grid.auto_grid`).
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
        elements = [HoleFillingElement.from_plus(h) for h in hole_filling]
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
