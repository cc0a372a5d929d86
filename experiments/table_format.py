"""The cells and columns that every experiments table shares (METHODS, COLUMNS, one cell's
format, a markdown table)."""

from __future__ import annotations

from typing import Any, Iterable

from inrjax.app.summary import TABLE_COLUMNS as COLUMNS  # shared with the HTML report
from inrjax.app.summary import cell as fmt

__all__ = ["COLUMNS", "METHODS", "METHOD_NAMES", "SCAN_NAMES", "fmt", "markdown", "number"]

METHODS = ("compounding", "inr", "inr_ensemble")
METHOD_NAMES = {"compounding": "no INR (compounding)", "inr": "with INR",
                "inr_ensemble": "with INR, seed ensemble (mean probability of the seeds)"}
SCAN_NAMES = {"breath_hold": "breath-hold button", "free": "free breathing"}


def markdown(header: list[str], rows: Iterable[list[str]]) -> str:
    rows = list(rows)
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def number(method: dict[str, Any], key: str) -> float | None:
    v = method.get(key)
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None
