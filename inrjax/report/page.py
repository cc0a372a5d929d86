"""``report.html``: one self-contained page per run, and one per multirun, that open from disk offline.

plotly's JavaScript bundle (the ``plotly`` package's own ``plotly.min.js``) is inlined once per page;
the page loads nothing from the network. Each section is built from what the run's files hold; a
missing file leaves a note where its section would be, never a traceback.
"""

from __future__ import annotations

import base64
import html
import logging
from pathlib import Path
from typing import Any

import yaml

from inrjax.app.summary import SUMMARY_KEYS, TABLE_COLUMNS, cell, fmt
from inrjax.io.atomic import write_text
from inrjax.report.run_files import RunFiles, read_run

log = logging.getLogger(__name__)

STYLE = """body{font-family:system-ui,sans-serif;margin:1.5em auto;max-width:1200px;color:#222}
table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}
th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}.note{color:#a33;white-space:pre-wrap}
img.thumb{height:90px}"""
TRUTH_KEYS = {"max_diameter_mm": "truth_max_diameter_imaged_mm"}


def _page(title: str, body: list[str]) -> str:
    from plotly.offline import get_plotlyjs

    return (f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{STYLE}</style><script type='text/javascript'>{get_plotlyjs()}</script></head>"
            f"<body><h1>{html.escape(title)}</h1>\n" + "\n".join(body) + "\n</body></html>\n")


def _table(header: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _figure(fig, div_id: str) -> str:
    return fig.to_html(full_html=False, include_plotlyjs=False, div_id=div_id, config={"responsive": True})


def _section(title: str, build, *args) -> str:
    """``<h2>title</h2>`` and the figure or table ``build(*args)`` makes; a note if it fails."""
    try:
        return f"<h2>{html.escape(title)}</h2>\n{build(*args)}"
    except Exception as e:  # a section must never take the report down with it
        log.warning("report: %s: %s", title, e)
        return f"<h2>{html.escape(title)}</h2><p class='note'>not drawn: {html.escape(f'{type(e).__name__}: {e}')}</p>"


def metrics_tables(metrics: dict[str, Any]) -> str:
    """The summary's two tables: the run's scalars, and one column per method with the truth beside."""
    scalars = [[html.escape(k), html.escape(fmt(v))] for k, v in metrics.items()
               if isinstance(v, (int, float)) and not isinstance(v, bool)]
    methods = metrics.get("methods", {})
    names = list(methods)
    rows = []
    for k in SUMMARY_KEYS:
        if any(k in methods[n] for n in names):
            truth = metrics.get(TRUTH_KEYS.get(k, ""), None)
            rows.append([k] + [html.escape(fmt(methods[n].get(k))) for n in names] + [html.escape(fmt(truth))])
    out = _table(["metric"] + names + ["truth"], rows) if rows else "<p>no method was scored</p>"
    notes = [f"{n}: {methods[n]['mesh_error']}" for n in names if "mesh_error" in methods[n]]
    if metrics.get("mesh_skipped"):
        notes.append(metrics["mesh_skipped"])
    if notes:
        out += "<p class='note'>" + html.escape("\n".join(notes)) + "</p>"
    return out + "<details><summary>every scalar</summary>" + _table(["key", "value"], scalars) + "</details>"


def run_report_html(run: RunFiles) -> str:
    """The HTML of one run's report (sections for what its files hold, a note of what is missing)."""
    from inrjax.report import figures  # plotly: imported by the report only (the GPU machine lacks it)

    body = []
    if run.missing:
        body.append("<p class='note'>Missing or unreadable in this run folder, so their sections are left out:\n"
                    + html.escape("\n".join(run.missing)) + "</p>")
    if run.metrics is not None:
        body.append(_section("Metrics", metrics_tables, run.metrics))
    sel = run.selection
    if sel is not None and "trajectory" in sel:
        body.append(_section("Trajectory and contact force (paper Fig. 5)",
                             lambda: _figure(figures.trajectory_figure(sel), "trajectory")))
    if run.meshes:
        def meshes():
            fig, faces = figures.mesh_figure(run.meshes)
            shown = ", ".join(f"{figures.NAMES[k]} {n:,}" for k, n in faces.items())
            return _figure(fig, "meshes") + f"<p>faces shown (decimated for display only): {shown}</p>"
        body.append(_section("Meshes (coloured by distance to the truth)", meshes))
    if run.fields is not None:
        labels = not (run.metrics or {}).get("mesh_skipped")
        body.append(_section("Slices along the sweep", lambda: _figure(
            figures.slice_figure(run.fields, sel, labels), "slices")))
    if run.history:
        kept = (run.metrics or {}).get("kept_step")
        if kept is None and "kept_epoch" in (run.metrics or {}):
            kept = run.history[-1].get("kept_step")
        body.append(_section("Loss per head", lambda: _figure(figures.loss_figure(run.history, kept), "loss")))
    if run.config is not None:
        body.append("<details><summary>config.json</summary><pre>"
                    + html.escape(yaml.safe_dump(run.config, sort_keys=False)) + "</pre></details>")
    title = f"inrjax run {(run.config or {}).get('experiment', '')}: {run.path}"
    return _page(title, body)


def write_run_report(path: str | Path) -> Path:
    """Write ``<path>/report.html`` from the run's files; returns its path."""
    run = read_run(path)
    out = Path(path) / "report.html"
    write_text(out, run_report_html(run))
    return out


def job_dirs(path: Path) -> list[Path]:
    """The job folders under a multirun folder: those with a ``metrics.json`` or a ``config.json``."""
    found = {p.parent for p in path.rglob("metrics.json")} | {p.parent for p in path.rglob("config.json")}
    return sorted((p for p in found if p != path and "checkpoints" not in p.parts),
                  key=lambda p: [int(t) if t.isdigit() else t for t in p.relative_to(path).parts])


def _thumbnail(job: Path) -> str:
    png = job / "section.png"
    if not png.exists():
        return "-"
    return f"<img class='thumb' src='data:image/png;base64,{base64.b64encode(png.read_bytes()).decode()}'>"


def multirun_report_html(path: Path, jobs: list[Path]) -> str:
    """One comparison table of every job (its overrides, then the experiments tables' INR columns and
    compounding's roughness and ASSD), a thumbnail of each job's section, and a link to its report."""
    header = ["job", "overrides", "train frames"] + [t for _, t, _ in TABLE_COLUMNS] + [
        "compounding roughness mean (mm)", "compounding ASSD (mm)", "INR / compounding held-out PSNR (dB)",
        "section"]
    rows, notes = [], []
    for job in jobs:
        run = read_run(job)
        rel = job.relative_to(path)
        link = f"<a href='{html.escape(str(rel / 'report.html'))}'>{html.escape(str(rel))}</a>"
        if run.metrics is None:
            notes.append(f"{rel}: no metrics.json (unfinished or failed)")
            rows.append([link, "-", "-"] + ["-"] * (len(header) - 3))
            continue
        ov = job / ".hydra" / "overrides.yaml"
        overrides = " ".join(yaml.safe_load(ov.read_text()) or []) if ov.exists() else "-"
        inr = run.metrics.get("methods", {}).get("inr", {})
        comp = run.metrics.get("methods", {}).get("compounding", {})
        rows.append([link, html.escape(overrides), html.escape(fmt(run.metrics.get("train_frames")))]
                    + [html.escape(cell(inr, k, s)) for k, _, s in TABLE_COLUMNS]
                    + [cell(comp, "laplacian_mean_mm", "{:.3f}"), cell(comp, "assd_mm", "{:.2f}"),
                       f"{cell(inr, 'holdout_psnr_db', '{:.2f}')} / {cell(comp, 'holdout_psnr_db', '{:.2f}')}",
                       _thumbnail(job)])
    body = [_table(header, rows)]
    if notes:
        body.append("<p class='note'>" + html.escape("\n".join(notes)) + "</p>")
    return _page(f"inrjax multirun: {path}", body)


def write_report(path: str | Path) -> Path:
    """Write the report of a run folder, or of a multirun folder (each job's too, then the comparison
    page); returns the page written at ``path``."""
    path = Path(path)
    if not path.is_dir():
        raise FileNotFoundError(f"{path}: no such run or multirun folder")
    if (path / "metrics.json").exists() or (path / "config.json").exists() or not job_dirs(path):
        return write_run_report(path)
    jobs = job_dirs(path)
    for job in jobs:
        write_run_report(job)
    out = path / "report.html"
    write_text(out, multirun_report_html(path, jobs))
    return out
