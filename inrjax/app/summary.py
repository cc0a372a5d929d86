"""The table a run prints at its end: its scalars, then one column per method."""

from __future__ import annotations

from typing import Any

SUMMARY_KEYS = ("laplacian_mean_mm", "laplacian_median_mm", "volume_change", "assd_mm", "hd95_mm", "dice",
                "max_diameter_mm", "diameter_error_mm", "ellipse_diameter_error_mm", "watertight",
                "holdout_psnr_db", "holdout_ssim")


# The columns of every experiments table and of the multirun report: (metrics.json key, column title, format)
TABLE_COLUMNS = (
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


COHORT_KEYS = ("laplacian_mean_mm", "assd_mm", "hd95_mm", "dice", "diameter_error_mm")


def fmt(v: Any) -> str:
    """One value as the summaries print it."""
    return f"{v:.4g}" if isinstance(v, float) else ("-" if v is None else str(v))


def summary_table(metrics: dict[str, Any]) -> str:
    """Aligned text: the run's scalars, then one column per method (INR, compounding)."""
    rows = [(k, v) for k, v in metrics.items() if isinstance(v, (int, float)) and not isinstance(v, bool)]
    width = max(len(k) for k, _ in rows)
    lines = [f"  {k:<{width}}  {fmt(v)}" for k, v in rows]
    methods = metrics.get("methods", {})
    if methods:
        names = list(methods)
        lines.append("")
        lines.append(f"  {'metric':<26}" + "".join(f"{n:>14}" for n in names))
        for k in SUMMARY_KEYS:
            if any(k in methods[n] for n in names):
                lines.append(f"  {k:<26}" + "".join(f"{fmt(methods[n].get(k, '-')):>14}" for n in names))
        for n in names:
            if "mesh_error" in methods[n]:
                lines.append(f"  {n}: {methods[n]['mesh_error']}")
    return "\n".join(lines)


def cohort_table(metrics: dict[str, dict[str, Any]]) -> str:
    """Markdown, one row per volunteer of ``{name: metrics}``: training frames, then the INR's and
    compounding's :data:`COHORT_KEYS`."""
    cells = [(m, k) for m in ("inr", "compounding") for k in COHORT_KEYS]
    head = ["volunteer", "train frames"] + [f"{m} {k}" for m, k in cells]
    rows = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, run in metrics.items():
        methods = run.get("methods", {})
        vals = [name, fmt(run.get("train_frames"))] + [fmt(methods.get(m, {}).get(k)) for m, k in cells]
        rows.append("| " + " | ".join(vals) + " |")
    return "\n".join(rows) + "\n"


def cell(method: dict[str, Any], key: str, spec: str) -> str:
    """One cell: the value (seed mean) and, when several seeds ran, ``± std``."""
    v = method.get(key)
    if not isinstance(v, (int, float)) or isinstance(v, bool):
        return "-"
    out = spec.format(v)
    std = method.get(f"{key}_std")
    if isinstance(std, (int, float)) and std > 0:
        out += " ± " + spec.replace("+", "").format(std)
    return out
