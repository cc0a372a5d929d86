"""The table a run prints at its end: its scalars, then one column per method."""

from __future__ import annotations

from typing import Any

SUMMARY_KEYS = ("laplacian_mean_mm", "laplacian_median_mm", "volume_change", "assd_mm", "hd95_mm", "dice",
                "max_diameter_mm", "diameter_error_mm", "ellipse_diameter_error_mm", "watertight")


def summary_table(metrics: dict[str, Any]) -> str:
    """Aligned text: the run's scalars, then one column per method (INR, compounding)."""
    fmt = lambda v: f"{v:.4g}" if isinstance(v, float) else str(v)  # noqa: E731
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
