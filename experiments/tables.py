"""Markdown tables and the paper's findings from finished runs; writes each experiment's page.

    python -m experiments.tables table1 multirun/table1/<date>/<time> [--no-comp multirun/no_compensation/...]
    python -m experiments.tables ablation multirun/ablate_encoding/<date>/<time>
    python -m experiments.tables motion_vs_gating multirun/motion_vs_gating/<date>/<time>
    python -m experiments.tables selection multirun/select_encoding/<date>/<time> [--key inr.num_freqs]
    python -m experiments.tables ablate_world multirun/ablate_world/<date>/<time>
    python -m experiments.tables table1_meshing TABLE1_DIR --both-paper DIR --both-cubes DIR
    python -m experiments.tables correct_world multirun/correct_world/<stamp>

Each writes its table into the experiment's page, ``results/experiments/<experiment>.md`` (the
runs' ``experiment``), between the markers ``<!-- BEGIN name -->`` and ``<!-- END name -->``
(``--name``, default: the experiment), leaving the rest of the page as it is; ``--page PATH``
writes another file, ``--pages DIR`` another folder of pages, ``--no-page`` only prints.

Every number comes from the runs' ``metrics.json``; nothing here is typed by hand.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

from experiments.correct_tables import correct_findings, correct_world_table, pose_table
from experiments.real_tables import real_recordings_table
from experiments.motion_tables import motion_findings, motion_vs_gating_table
from experiments.results import Run, find_runs, table1_order
from experiments.table_format import COLUMNS, METHOD_NAMES, METHODS, SCAN_NAMES, fmt, markdown
from experiments.table_format import number as _num
from experiments.world_tables import ablate_world_table, meshing_findings, meshing_table, source_effects

def table1(runs: list[Run]) -> str:
    """One row per (volunteer, scan, method), the paper's roughness rows first, then accuracy."""
    header = ["volunteer", "scan", "method", "train frames"] + [c[1] for c in COLUMNS]
    rows = []
    for r in table1_order(runs):
        for m in METHODS:
            if m not in r.metrics.get("methods", {}):
                continue
            rows.append([r.volunteer.upper(), SCAN_NAMES.get(r.scan, r.scan), METHOD_NAMES[m],
                         str(r.metrics.get("train_frames", "-"))]
                        + [fmt(r.method(m), k, s) for k, _, s in COLUMNS])
    return markdown(header, rows)


def paper_layout(runs: list[Run]) -> str:
    """Table I as the paper lays it out: columns = (volunteer, scan), rows = method x mean/median."""
    cells = table1_order(runs)
    header = ["", ""] + [f"{r.volunteer.upper()} {SCAN_NAMES.get(r.scan, r.scan)}" for r in cells]
    rows = []
    for m in (m for m in METHODS if any(r.method(m) for r in cells)):
        for key, name in (("laplacian_mean_mm", "mean"), ("laplacian_median_mm", "median")):
            rows.append([METHOD_NAMES[m], name] + [fmt(r.method(m), key, "{:.3f}") for r in cells])
    return markdown(header, rows)


def findings(runs: list[Run], no_comp: list[Run] | None = None) -> list[tuple[str, bool, str]]:
    """The issue's acceptance statements, each ``(statement, holds, the numbers behind it)``."""
    out = []
    for r in sorted(runs, key=lambda r: (r.volunteer, r.scan)):
        cell = f"{r.volunteer.upper()} {SCAN_NAMES.get(r.scan, r.scan)}"
        inr, comp = r.method("inr"), r.method("compounding")
        if not inr or not comp or "mesh_error" in inr or "mesh_error" in comp:
            out.append((f"{cell}: both methods meshed", False, json.dumps({"inr": inr, "comp": comp})[:200]))
            continue
        mean = (inr["laplacian_mean_mm"], comp["laplacian_mean_mm"])
        med = (inr["laplacian_median_mm"], comp["laplacian_median_mm"])
        out.append((f"{cell}: INR roughness lower than compounding (mean and median)",
                    mean[0] < mean[1] and med[0] < med[1],
                    f"mean {mean[1]:.3f} -> {mean[0]:.3f}, median {med[1]:.3f} -> {med[0]:.3f} mm"))
        if "volume_change" in inr:
            out.append((f"{cell}: INR volume change within 5 %", abs(inr["volume_change"]) <= 0.05,
                        f"{inr['volume_change']:+.1%} (compounding {comp.get('volume_change', float('nan')):+.1%})"))
        if "assd_mm" in inr:
            out.append((f"{cell}: INR ASSD no worse than compounding", inr["assd_mm"] <= comp["assd_mm"],
                        f"{inr['assd_mm']:.2f} vs {comp['assd_mm']:.2f} mm"))
        ens = r.method("inr_ensemble")
        if ens and "mesh_error" not in ens and "assd_mm" in ens:
            # the seeds' mean probability, meshed once: the INR result a multi-seed job delivers
            out.append((f"{cell}: INR seed ensemble roughness lower (mean and median) and ASSD no worse than "
                        "compounding",
                        ens["laplacian_mean_mm"] < mean[1] and ens["laplacian_median_mm"] < med[1]
                        and ens["assd_mm"] <= comp["assd_mm"],
                        f"mean {mean[1]:.3f} -> {ens['laplacian_mean_mm']:.3f}, median {med[1]:.3f} -> "
                        f"{ens['laplacian_median_mm']:.3f} mm; ASSD {ens['assd_mm']:.2f} vs {comp['assd_mm']:.2f} mm"))
        if "diameter_error_mm" in inr:
            out.append((f"{cell}: INR max diameter within 1 mm of the truth", abs(inr["diameter_error_mm"]) <= 1.0,
                        f"{inr['max_diameter_mm']:.1f} vs truth {inr['max_diameter_mm'] - inr['diameter_error_mm']:.1f}"
                        f" mm ({inr['diameter_error_mm']:+.2f})"))
        if "ellipse_diameter_error_mm" in inr:
            e = inr["ellipse_diameter_error_mm"]
            out.append((f"{cell}: INR max diameter within 1 mm of the truth, read by moment ellipses", abs(e) <= 1.0,
                        f"{e:+.2f} mm (compounding {comp.get('ellipse_diameter_error_mm', float('nan')):+.2f})"))
    for nc in no_comp or []:
        free = [r for r in runs if r.volunteer == nc.volunteer and r.scan == "free"]
        if not free:
            continue
        a, b = free[0].method("inr").get("assd_mm"), nc.method("inr").get("assd_mm")
        if a is not None and b is not None:
            out.append((f"{nc.volunteer.upper()} free breathing: exhale filter beats no compensation on ASSD (INR)",
                        a < b, f"{a:.2f} (exhale) vs {b:.2f} mm (all frames)"))
    return out


def findings_markdown(items: list[tuple[str, bool, str]]) -> str:
    return "\n".join(f"- {'holds' if ok else '**does not hold**'}: {s} ({nums})" for s, ok, nums in items)


def no_compensation_table(runs: list[Run], table1_runs: list[Run]) -> str:
    """INR (and compounding) with every frame against the exhale-gated free-breathing cell."""
    header = ["volunteer", "frames", "method", "train frames"] + [c[1] for c in COLUMNS]
    rows = []
    for nc in sorted(runs, key=lambda r: r.volunteer):
        gated = [r for r in table1_runs if r.volunteer == nc.volunteer and r.scan == "free"]
        for label, r in [("all (no compensation)", nc)] + [("exhale gated", g) for g in gated]:
            for m in METHODS:
                if r.method(m):
                    rows.append([r.volunteer.upper(), label, METHOD_NAMES[m], str(r.metrics.get("train_frames"))]
                                + [fmt(r.method(m), k, s) for k, _, s in COLUMNS])
    return markdown(header, rows)


def swept_keys(runs: list[Run]) -> list[str]:
    """Override keys whose value differs between runs (what an ablation grid varied)."""
    values: dict[str, set] = {}
    for r in runs:
        for o in r.overrides:
            k, _, v = o.lstrip("+~").partition("=")
            values.setdefault(k, set()).add(v)
    return [k for k, v in values.items() if len(v) > 1]


def ablation_table(runs: list[Run]) -> str:
    """One row per job of an ablation multirun: the swept values, then INR metrics (seed mean ± std)."""
    keys = swept_keys(runs)
    header = keys + ["train frames", "seeds", "meshes (INR / compounding)"] + [c[1] for c in COLUMNS] + [
        "compounding roughness mean (mm)", "compounding ASSD (mm)"]
    rows = []
    for r in runs:
        inr = r.method("inr")
        meshes = f"{inr.get('mesh_method', '-')} / {r.method('compounding').get('mesh_method', '-')}"
        rows.append([str(r.override(k)) for k in keys]
                    + [str(r.metrics.get("train_frames")), str(inr.get("seeds", 1)), meshes]
                    + [fmt(inr, k, s) for k, _, s in COLUMNS]
                    + [fmt(r.method("compounding"), "laplacian_mean_mm", "{:.3f}"),
                       fmt(r.method("compounding"), "assd_mm", "{:.2f}")])
    return markdown(header, rows)


def selection(runs: list[Run], key: str, criterion: str = "assd_mm") -> tuple[str, str]:
    """Choose ``key``'s value by the lowest INR ``criterion`` averaged over the volunteers.

    For a multirun of tuning volunteers x values of ``key`` (``select_encoding``): one row per
    value with each metric's mean over the volunteers (of the seed means) and which
    volunteers ran it; only a value with ``criterion`` on every volunteer may be chosen. Returns
    ``(markdown table, chosen value)``.
    """
    by_value: dict[str, list[Run]] = {}
    for r in runs:
        by_value.setdefault(str(r.override(key)), []).append(r)
    header = [key, "volunteers"] + [f"mean {c[1]}" for c in COLUMNS] + ["mean compounding ASSD (mm)"]
    every_volunteer = {r.volunteer for r in runs}
    rows, score = [], {}
    for value, group in sorted(by_value.items(), key=lambda kv: _sortable(kv[0])):
        def mean(name: str, k: str) -> float | None:
            xs = [_num(r.method(name), k) for r in group]
            xs = [x for x in xs if x is not None]
            return sum(xs) / len(xs) if xs else None
        cells = {k: mean("inr", k) for k, _, _ in COLUMNS}
        on_every = {r.volunteer for r in group if _num(r.method("inr"), criterion) is not None}
        if on_every == every_volunteer:
            score[value] = mean("inr", criterion)
        comp = mean("compounding", "assd_mm")
        rows.append([value, ", ".join(r.volunteer for r in group)]
                    + [("-" if cells[k] is None else s.format(cells[k])) for k, _, s in COLUMNS]
                    + ["-" if comp is None else f"{comp:.2f}"])
    if not score:
        raise ValueError(f"selection: no value of {key} has {criterion} on every volunteer")
    chosen = min(score, key=score.get)
    return markdown(header, rows), chosen


def _sortable(v: str):
    try:
        return (0, float(v), v)
    except ValueError:
        return (1, 0.0, v)


def run_facts(runs: list[Run]) -> str:
    """Device, total job time and the command line behind a set of runs."""
    envs = [json.loads((r.path / "env.json").read_text()) for r in runs if (r.path / "env.json").exists()]
    kinds = sorted({f"{e.get('device_kind', e.get('backend'))} ({e.get('backend')})" for e in envs})
    total = sum(float(r.metrics.get("total_seconds", 0.0)) for r in runs)
    shas = sorted({str(e.get("git_sha"))[:8] for e in envs})
    resumed = sum("resumed_after_chunk" in r.metrics for r in runs)
    note = (f"; {resumed} resumed from checkpoints, whose time before them is not counted"
            if resumed else "")
    return (f"{len(runs)} jobs on {', '.join(kinds) or 'unknown device'}; "
            f"{total / 60:.1f} min of job time in all{note} (commit {', '.join(shas)})")


PAGES = Path("results/experiments")


def page_path(pages: Path, experiment: str) -> Path:
    """The result page of ``experiment``: ``<pages>/<experiment>.md``."""
    return pages / f"{experiment}.md"


def put_in_page(page: Path, name: str, body: str, title: str | None = None) -> None:
    """Replace the block between ``<!-- BEGIN name -->`` and ``<!-- END name -->`` (append if
    absent); a new page starts with ``# title`` (default: its file name)."""
    from inrjax.io.atomic import write_text

    text = page.read_text() if page.exists() else f"# {title or page.stem}\n"
    begin, end = f"<!-- BEGIN {name} -->", f"<!-- END {name} -->"
    block = f"{begin}\n{body.strip()}\n{end}"
    pattern = re.compile(re.escape(begin) + ".*?" + re.escape(end), re.S)
    text = pattern.sub(lambda _: block, text) if pattern.search(text) else text.rstrip() + f"\n\n{block}\n"
    page.parent.mkdir(parents=True, exist_ok=True)
    write_text(page, text)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("kind", choices=("table1", "ablation", "no_compensation", "motion_vs_gating", "selection",
                                     "ablate_world", "table1_meshing", "correct_world", "real_recordings"))
    ap.add_argument("runs", nargs="+", help="run or multirun directories")
    ap.add_argument("--no-comp", nargs="*", default=[], help="table1: no_compensation run dirs (ASSD finding)")
    ap.add_argument("--table1", nargs="*", default=[], help="no_compensation: the table1 run dirs to compare")
    ap.add_argument("--page", type=Path, help="write the table into this file, between its markers "
                    "(default: <pages>/<experiment>.md)")
    ap.add_argument("--pages", type=Path, default=PAGES, help="folder of the experiments' pages (default: %(default)s)")
    ap.add_argument("--no-page", action="store_true", help="print the table only")
    ap.add_argument("--name", help="block name (default: the runs' experiment, else the kind)")
    ap.add_argument("--command", default="", help="the command that made the runs, quoted in the page")
    ap.add_argument("--key", default="inr.num_freqs", help="selection: the swept key to choose")
    ap.add_argument("--both-paper", nargs="*", default=[], help="table1_meshing: the runs re-meshed by the paper chain")
    ap.add_argument("--both-cubes", nargs="*", default=[], help="table1_meshing: the runs re-meshed by marching cubes")
    ap.add_argument("--set", nargs=2, action="append", default=[], metavar=("NAME", "DIR"),
                    help="table1_meshing: a further set of runs under its own name (repeat)")
    ap.add_argument("--criterion", default="assd_mm", help="selection: the INR metric to minimise")
    a = ap.parse_args(argv)
    runs = find_runs(*a.runs)
    if a.kind == "table1":
        nc = find_runs(*a.no_comp) if a.no_comp else []
        body = (f"{paper_layout(runs)}\n\n{table1(runs)}\n\nFindings (issue 7 acceptance):\n\n"
                f"{findings_markdown(findings(runs, nc))}")
    elif a.kind == "no_compensation":
        body = no_compensation_table(runs, find_runs(*a.table1) if a.table1 else [])
    elif a.kind == "motion_vs_gating":
        body = (f"{motion_vs_gating_table(runs)}\n\nFindings (issue 10 acceptance; roughness and accuracy "
                f"of the INR mesh):\n\n{findings_markdown(motion_findings(runs))}")
    elif a.kind == "selection":
        summary, chosen = selection(runs, a.key, a.criterion)
        title = {k: t for k, t, _ in COLUMNS}.get(a.criterion, a.criterion)
        body = (f"{ablation_table(runs)}\n\nMean over the volunteers; chosen by the lowest mean INR "
                f"{title}: **{a.key} = {chosen}**\n\n{summary}")
    elif a.kind == "ablate_world":
        effects, found = source_effects(runs)
        body = (f"{ablate_world_table(runs)}\n\nEach source alone against the ideal world (mean over the "
                f"volunteers of the seed means; volume change and diameter error by magnitude):\n\n{effects}"
                f"\n\nFindings:\n\n{findings_markdown(found)}")
    elif a.kind == "correct_world":
        body = (f"{correct_world_table(runs)}\n\nPose error against the simulator's truth (training frames; "
                f"frame-to-frame: the sweep's common error removed):\n\n{pose_table(runs)}\n\nFindings "
                f"(issue 35 targets):\n\n{findings_markdown(correct_findings(runs))}")
    elif a.kind == "real_recordings":
        body = (f"{real_recordings_table(runs)}\n\nHeld-out frames: every 4th; both methods scored on the pixels "
                "compounding covers (PSNR peak 1, SSIM 7x7); the INR's as seed mean ± sd.")
    elif a.kind == "table1_meshing":
        sets = {"as the paper (INR paper chain, compounding marching cubes)": runs}
        if a.both_paper:
            sets["both by the paper chain"] = find_runs(*a.both_paper)
        if a.both_cubes:
            sets["both by marching cubes"] = find_runs(*a.both_cubes)
        for name, path in a.set:
            sets[name] = find_runs(path)
        body = (f"{meshing_table(sets)}\n\nFindings (does the INR's roughness advantage survive equal "
                f"meshing?):\n\n{findings_markdown(meshing_findings(sets))}")
    else:
        body = ablation_table(runs)
    facts = run_facts(runs)
    if a.command:
        body = f"`{a.command}`\n\n{facts}\n\n{body}"
    else:
        body = f"{facts}\n\n{body}"
    experiment = runs[0].config.get("experiment") or a.kind
    name = a.name or experiment
    if a.kind in ("ablation", "selection"):
        body = f"### {name}\n\n{body}"
    print(body)
    if not a.no_page:
        put_in_page(a.page or page_path(a.pages, experiment), name, body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
