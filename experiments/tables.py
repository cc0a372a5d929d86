"""Markdown tables and the paper's findings from finished runs; writes each experiment's page.

    python -m experiments.tables table1 multirun/table1/<date>/<time> [--no-comp multirun/no_compensation/...]
    python -m experiments.tables ablation multirun/ablate_encoding/<date>/<time>
    python -m experiments.tables motion_vs_gating multirun/motion_vs_gating/<date>/<time>
    python -m experiments.tables selection multirun/select_encoding/<date>/<time> [--key inr.num_freqs]

Each writes its table into the experiment's page, ``results/experiments/<experiment>.md`` (the
runs' ``experiment``), between the markers ``<!-- BEGIN name -->`` and ``<!-- END name -->``
(``--name``, default: the experiment), leaving the rest of the page as it is; ``--page PATH``
writes another file, ``--pages DIR`` another folder of pages, ``--no-page`` only prints.

Every number comes from the runs' ``metrics.json``; nothing here is typed by hand.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path
from typing import Any, Iterable

from experiments.results import Run, find_runs, table1_order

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


# breathing modes of motion_vs_gating, in table order, and their names
COMPENSATION = ("exhale", "none", "motion", "motion_oracle")
COMPENSATION_NAMES = {"exhale": "exhale gating", "none": "all frames, no compensation",
                      "motion": "all frames, motion model",
                      "motion_oracle": "all frames, motion model with the true w (oracle)"}
# Table I's columns (titles, formats), accuracy first
MOTION_COLUMNS = tuple({c[0]: c for c in COLUMNS}[k] for k in (
    "assd_mm", "hd95_mm", "dice", "laplacian_mean_mm", "diameter_error_mm", "volume_change"))


def by_volunteer(runs: list[Run]) -> dict[str, dict[str, Run]]:
    """``{volunteer: {breathing mode: run}}``, volunteers in name order (v1, v2 before r1.. by name)."""
    out: dict[str, dict[str, Run]] = {}
    def natural(name: str):  # s7 before s11
        return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]

    for r in sorted(runs, key=lambda r: (r.volunteer[0] != "v", natural(r.volunteer))):
        out.setdefault(r.volunteer, {})[r.filter] = r
    return out


def _num(method: dict[str, Any], key: str) -> float | None:
    v = method.get(key)
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None


def _w(v) -> str:
    return "(" + ", ".join(f"{x:+.2f}" for x in v) + ")" if isinstance(v, list) else "-"


def motion_vs_gating_table(runs: list[Run]) -> str:
    """Per volunteer, the INR of each breathing compensation: accuracy, roughness, diameter, and
    for the motion model its learned ``w`` against the simulator's."""
    header = ["volunteer", "compensation", "train frames"] + [c[1] for c in MOTION_COLUMNS] + [
        "diameter error vs the sweep's truth (mm)", "learned w (mm/mm)", "true w (mm/mm)"]
    rows = []
    for vol, modes in by_volunteer(runs).items():
        sweep_truth = sweep_truth_diameter(modes)
        for mode in COMPENSATION:
            r = modes.get(mode)
            if r is None:
                continue
            inr = r.method("inr")
            cells = [fmt(inr, k, spec) for k, _, spec in MOTION_COLUMNS]
            if "mesh_error" in inr:
                cells[0] = f"mesh failed: {inr['mesh_error'][:40]}"
            e = _sweep_error(inr, sweep_truth)
            cells.append("-" if e is None else f"{e:+.2f}")
            rows.append([vol.upper(), COMPENSATION_NAMES.get(mode, mode), str(r.metrics.get("train_frames", "-"))]
                        + cells + [_w(r.metrics.get("motion_w")), _w(r.metrics.get("motion_w_true"))])
    return markdown(header, rows)


def sweep_truth_diameter(modes: dict[str, Run]) -> float | None:
    """The true maximum diameter inside the whole sweep's imaged region (each method is otherwise
    scored inside its own imaged region, and gating's ends at the last exhale, short of an
    aneurysm the sweep ends in): the oracle's imaged truth where it ran (its frames are mapped
    by the true motion, so its region is the anatomy the sweep saw), else the largest of the
    runs' (a wrong ``w`` moves a region's ends)."""
    oracle = modes.get("motion_oracle")
    v = None if oracle is None else oracle.metrics.get("truth_max_diameter_imaged_mm")
    if isinstance(v, (int, float)):
        return float(v)
    vals = [v for v in (r.metrics.get("truth_max_diameter_imaged_mm") for r in modes.values())
            if isinstance(v, (int, float))]
    return max(vals) if vals else None


def _sweep_error(method: dict[str, Any], sweep_truth: float | None) -> float | None:
    """A method's maximum diameter minus the whole sweep's true one (mm), where both are known."""
    d = _num(method, "max_diameter_mm")
    return None if d is None or sweep_truth is None else d - sweep_truth


def _against_gating(mo: dict[str, Any], ga: dict[str, Any], sweep_truth: float | None) -> dict[str, tuple]:
    """``(motion, gating)`` pairs of ASSD, diameter error (each in its own imaged region), the
    diameter error against the whole sweep's truth, and roughness mean."""
    return {"assd": (_num(mo, "assd_mm"), _num(ga, "assd_mm")),
            "diameter": (_num(mo, "diameter_error_mm"), _num(ga, "diameter_error_mm")),
            "sweep_diameter": (_sweep_error(mo, sweep_truth), _sweep_error(ga, sweep_truth)),
            "roughness": (_num(mo, "laplacian_mean_mm"), _num(ga, "laplacian_mean_mm"))}


def _lower(pair: tuple, absolute: bool = False) -> bool:
    if None in pair:
        return False
    a, b = (abs(x) for x in pair) if absolute else pair
    return a < b


def motion_findings(runs: list[Run]) -> list[tuple[str, bool, str]]:
    """Issue 10's acceptance, per volunteer and overall: the motion model's ASSD and |diameter
    error| below gating's, at similar or lower roughness (within 10 % of gating's or below).
    Also the diameter against the whole sweep's truth, and the oracle (true ``w``) where run."""
    out, wins = [], {"assd": 0, "diameter": 0, "both": 0, "sweep_diameter": 0}
    vols = by_volunteer(runs)
    n = 0
    f = lambda v, spec: "-" if v is None else spec.format(v)  # noqa: E731
    for vol, modes in vols.items():
        if "motion" not in modes or "exhale" not in modes:
            continue
        n += 1
        c = _against_gating(modes["motion"].method("inr"), modes["exhale"].method("inr"), sweep_truth_diameter(modes))
        win_a, win_d = _lower(c["assd"]), _lower(c["diameter"], True)
        wins["assd"] += win_a
        wins["diameter"] += win_d
        wins["both"] += win_a and win_d
        wins["sweep_diameter"] += _lower(c["sweep_diameter"], True)
        a, d, ro = c["assd"], c["diameter"], c["roughness"]
        out.append((f"{vol.upper()}: motion ASSD lower than gating's", win_a,
                    f"{f(a[0], '{:.3f}')} vs {f(a[1], '{:.3f}')} mm"))
        out.append((f"{vol.upper()}: motion |diameter error| lower than gating's", win_d,
                    f"{f(d[0], '{:+.3f}')} vs {f(d[1], '{:+.3f}')} mm"))
        out.append((f"{vol.upper()}: motion roughness similar (within 10 %) or lower", None not in ro
                    and ro[0] <= 1.1 * ro[1], f"{f(ro[0], '{:.3f}')} vs {f(ro[1], '{:.3f}')} mm"))
    need = math.ceil(0.8 * n)  # issue 10: 4 of 5
    out.append((f"motion beats gating on ASSD and diameter error on at least {need} of the {n} volunteers",
                wins["both"] >= need, f"ASSD {wins['assd']}/{n}, diameter {wins['diameter']}/{n}, "
                                  f"both {wins['both']}/{n}"))
    out.append((f"motion |diameter error| against the whole sweep's truth lower than gating's on at least {need} of {n}",
                wins["sweep_diameter"] >= need, f"{wins['sweep_diameter']}/{n}"))
    oracle = [_against_gating(m["motion_oracle"].method("inr"), m["exhale"].method("inr"), sweep_truth_diameter(m))
              for m in vols.values() if "motion_oracle" in m and "exhale" in m]
    if oracle:  # not the acceptance (it knows the truth): what a learned w could reach
        k = len(oracle)
        need_k = math.ceil(0.8 * k)
        wa, wd = sum(_lower(c["assd"]) for c in oracle), sum(_lower(c["diameter"], True) for c in oracle)
        ws = sum(_lower(c["sweep_diameter"], True) for c in oracle)
        out.append((f"(oracle, true w) motion beats gating on ASSD and diameter error on at least {need_k} of the {k}",
                    wa >= need_k and wd >= need_k, f"ASSD {wa}/{k}, diameter {wd}/{k}, diameter against the sweep's truth {ws}/{k}"))
    return out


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
    ap.add_argument("kind", choices=("table1", "ablation", "no_compensation", "motion_vs_gating", "selection"))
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
