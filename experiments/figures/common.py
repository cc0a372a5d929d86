"""Shared bits of the figure scripts: offscreen matplotlib, atomic PNG writes, run labels."""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from experiments.results import Run, find_runs  # noqa: E402
from inrjax.io.atomic import atomic_path  # noqa: E402

SCAN_NAMES = {"breath_hold": "breath-hold", "free": "free breathing"}
METHOD_COLOURS = {"compounding": "tab:gray", "inr": "tab:red", "truth": "tab:green"}


def cell_label(run: Run) -> str:
    return f"{run.volunteer.upper()} {SCAN_NAMES.get(run.scan, run.scan)}"


def save(fig, path: str | Path, dpi: int = 120) -> Path:
    """Write ``fig`` as a PNG atomically and close it."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, bbox_inches="tight", format="png")
    plt.close(fig)
    return path


def legend_below(fig, ax, fontsize: int = 8) -> None:
    """One legend for the whole figure (labels of ``ax``), under the panels, where it hides no bar."""
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), fontsize=fontsize)


def runs_and_out(argv, doc: str, default_out: str | None) -> tuple[list[Run], Path]:
    """Parse ``RUN_DIR... --out PNG`` (``--out`` required when ``default_out`` is None)."""
    ap = argparse.ArgumentParser(description=doc)
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--out", default=default_out, required=default_out is None)
    a = ap.parse_args(argv)
    return find_runs(*a.runs), Path(a.out)
