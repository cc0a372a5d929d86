"""The cells and columns that every experiments table shares (METHODS, COLUMNS, one cell's
format, a markdown table)."""

from __future__ import annotations

from typing import Any, Iterable

METHODS = ("compounding", "inr", "inr_ensemble")
METHOD_NAMES = {"compounding": "no INR (compounding)", "inr": "with INR",
                "inr_ensemble": "with INR, seed ensemble (mean probability of the seeds)"}
SCAN_NAMES = {"breath_hold": "breath-hold button", "free": "free breathing"}
# (metrics.json key, column title, format)
COLUMNS = (
    ("laplacian_mean_mm", "roughness mean (mm)", "{:.3f}"),
    ("laplacian_median_mm", "roughness median (mm)", "{:.3f}"),
    ("assd_mm", "ASSD (mm)", "{:.2f}"),
    ("hd95_mm", "HD95 (mm)", "{:.2f}"),
    ("dice", "Dice", "{:.3f}"),
    ("volume_change", "volume change", "{:+.1%}"),
    ("max_diameter_mm", "max diameter (mm)", "{:.1f}"),
    ("diameter_error_mm", "diameter error (mm)", "{:+.2f}"),
    # the same maximum read from each section's moment ellipse: no extreme value of surface noise
    ("ellipse_diameter_error_mm", "diameter error, moment ellipse (mm)", "{:+.2f}"),
)


def fmt(method: dict[str, Any], key: str, spec: str) -> str:
    """One cell: the value (seed mean) and, when several seeds ran, ``± std``."""
    v = method.get(key)
    if not isinstance(v, (int, float)) or isinstance(v, bool):
        return "-"
    out = spec.format(v)
    std = method.get(f"{key}_std")
    if isinstance(std, (int, float)) and std > 0:
        out += " ± " + spec.replace("+", "").format(std)
    return out


def markdown(header: list[str], rows: Iterable[list[str]]) -> str:
    rows = list(rows)
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def number(method: dict[str, Any], key: str) -> float | None:
    v = method.get(key)
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None
