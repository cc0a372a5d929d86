"""What inrjax reads from a PLUS device-set config XML: ``CoordinateDefinitions`` and
``VolumeReconstruction`` (with its ``HoleFillingElement`` children)."""

from __future__ import annotations

import dataclasses
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from inrjax.data.plus.sequence import parse_matrix
from inrjax.types import SweepError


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
        coords[(el.get("From"), el.get("To"))] = parse_matrix(
            el.get("Matrix"), f"{path}: Transform {el.get('From')}To{el.get('To')}"
        )
    vr = root.find(".//VolumeReconstruction")
    attrs = dict(vr.attrib) if vr is not None else {}
    holes = tuple(dict(e.attrib) for e in vr.iter("HoleFillingElement")) if vr is not None else ()
    return PlusConfig(path, coords, attrs, holes)
