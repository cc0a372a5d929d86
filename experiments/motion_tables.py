"""The motion_vs_gating tables: per volunteer, the INR of each breathing compensation, and the
findings (the motion model against gating, and the oracle's bound)."""

from __future__ import annotations

import math
import re
from typing import Any

from experiments.results import Run
from experiments.table_format import COLUMNS, fmt, markdown
from experiments.table_format import number as _num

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
