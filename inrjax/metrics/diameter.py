"""Aneurysm (AAA) diameter: the maximum diameter in planes orthogonal to the centreline, the
clinical measure (an oblique cut overstates it by 1/cos of the tilt).

The diameter of a section is its maximum caliper (Feret) width
(:func:`~inrjax.metrics.cross_section.section`); the aneurysm diameter is the maximum over the
centreline (:func:`~inrjax.metrics.tube_centreline.centreline`), away from the ends.
"""

from __future__ import annotations

import numpy as np

from inrjax.metrics.tube_centreline import centreline
from inrjax.types import Mesh


def max_diameter(mesh: Mesh, *, step_mm: float = 1.0, end_margin_mm: float | None = None, **kwargs) -> dict:
    """Maximum diameter (mm) in planes orthogonal to the centreline: the clinical AAA measure.

    Args:
      step_mm: centreline spacing, mm.
      end_margin_mm: ignore sections this close to either end of the centreline (default: the
        median section radius, where caps and cut ends distort the sections).
      **kwargs: passed to :func:`centreline`.
    Returns:
      ``max_diameter_mm``, ``location_mm [3]`` (centreline point of the maximum), ``s_mm [C]``,
      ``diameters_mm [C]`` (the profile; NaN inside the end margins), ``centreline [C, 3]``,
      ``max_ellipse_major_mm`` (the maximum of the sections' moment-ellipse major axes over
      the same profile: the noise-robust reading),
      ``at_end`` (bool: the maximum lies within one of its radii of the centreline's ends, so
      the widest part may lie beyond the mesh, e.g. a sweep that stopped on the aneurysm's
      shoulder; the value is then a lower bound and sensitive to where the mesh is cut).
    """
    cl = centreline(mesh, step_mm=step_mm, **kwargs)
    d = np.array([x["diameter_mm"] for x in cl["sections"]])
    s = cl["s_mm"]
    margin = 0.5 * float(np.median(d)) if end_margin_mm is None else float(end_margin_mm)
    inner = (s >= margin) & (s <= s[-1] - margin)
    if not inner.any():
        raise ValueError(f"mesh: centreline of {s[-1]:.3g} mm is shorter than twice the end margin {margin:.3g} mm")
    prof = np.where(inner, d, np.nan)
    i = int(np.nanargmax(prof))
    ellipse = np.array([x["ellipse_major_mm"] for x in cl["sections"]])[inner]
    at_end = bool(min(s[i], s[-1] - s[i]) < 0.5 * prof[i])
    return {
        "max_diameter_mm": float(prof[i]), "location_mm": cl["points"][i], "s_mm": s,
        "diameters_mm": prof, "centreline": cl["points"], "at_end": at_end,
        "max_ellipse_major_mm": float(ellipse.max()),
    }


def diameter_error(mesh: Mesh, true_max_diameter_mm: float, **kwargs) -> dict[str, float]:
    """Maximum-diameter error of ``mesh`` against the truth (mm), for ``metrics.json``: the
    caliper maximum (the headline) and the moment-ellipse reading (``ellipse_*``)."""
    md = max_diameter(mesh, **kwargs)
    got = md["max_diameter_mm"]
    return {
        "ellipse_max_diameter_mm": md["max_ellipse_major_mm"],
        "ellipse_diameter_error_mm": md["max_ellipse_major_mm"] - float(true_max_diameter_mm),
        "max_diameter_mm": got, "max_diameter_at_end": md["at_end"],
        "true_max_diameter_mm": float(true_max_diameter_mm),
        "diameter_error_mm": got - float(true_max_diameter_mm),
        "abs_diameter_error_mm": abs(got - float(true_max_diameter_mm)),
    }
