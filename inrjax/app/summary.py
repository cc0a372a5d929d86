"""The table a run prints at its end: its scalars, then one column per method."""

from __future__ import annotations

from typing import Any

SUMMARY_KEYS = ("laplacian_mean_mm", "laplacian_median_mm", "volume_change", "assd_mm", "hd95_mm", "dice",
                "max_diameter_mm", "diameter_error_mm", "ellipse_diameter_error_mm", "watertight",
                "holdout_psnr_db", "holdout_ssim")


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
