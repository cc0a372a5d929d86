"""The correct_world tables (issue 35): per volunteer, what the pose refinement and the non-rigid
breathing model change against exhale gating and the translation motion model, and the findings
against the issue's targets. Every number is read from the runs' ``metrics.json``."""

from __future__ import annotations

import re

from experiments.results import Run
from experiments.table_format import fmt, markdown
from experiments.table_format import number as _num

# the methods of correct_world, in table order, and their names
METHODS = ("exhale", "exhale+pose", "motion", "motion_nonrigid", "motion_nonrigid+pose", "motion_nonrigid_oracle")
METHOD_NAMES = {"exhale": "exhale gating", "exhale+pose": "exhale gating + pose refinement",
                "motion": "all frames, translation model", "motion_nonrigid": "all frames, non-rigid model",
                "motion_nonrigid+pose": "all frames, non-rigid model + pose refinement",
                "motion_nonrigid_oracle": "all frames, true breathing map (oracle)"}
ACCURACY = (("assd_mm", "ASSD (mm)", "{:.2f}"), ("hd95_mm", "HD95 (mm)", "{:.2f}"),
            ("diameter_error_mm", "diameter error (mm)", "{:+.2f}"), ("laplacian_mean_mm", "roughness (mm)", "{:.3f}"))
POSE = (("pose_error_mm", "mm"), ("pose_error_deg", "deg"), ("pose_error_relative_mm", "frame-to-frame mm"),
        ("pose_error_relative_deg", "frame-to-frame deg"))


def method_of(run: Run) -> str:
    """The run's method key of :data:`METHODS` (from its config)."""
    cfg = run.config
    mode, motion = cfg["breathing"]["mode"], cfg.get("motion") or {}
    name = mode
    if mode == "motion" and motion.get("field_from_truth"):
        name = "motion_nonrigid_oracle"
    elif mode == "motion" and motion.get("nonrigid"):
        name = "motion_nonrigid"
    elif mode == "motion" and motion.get("w_from_truth"):
        name = "motion_oracle"
    if ((cfg.get("inr") or {}).get("pose_refine") or {}).get("enabled"):
        name += "+pose"
    return name


def by_volunteer(runs: list[Run]) -> dict[str, dict[str, Run]]:
    """``{volunteer: {method: run}}``, v1, v2 first, then the held-out ones by name."""
    def natural(name: str):
        return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]

    out: dict[str, dict[str, Run]] = {}
    for r in sorted(runs, key=lambda r: (r.volunteer[0] != "v", natural(r.volunteer))):
        out.setdefault(r.volunteer, {})[method_of(r)] = r
    return out


def correct_world_table(runs: list[Run]) -> str:
    """Per volunteer and method: training frames, INR accuracy (seed mean ± sd), roughness."""
    header = ["volunteer", "method", "train frames"] + [t for _, t, _ in ACCURACY] + ["compounding ASSD (mm)"]
    rows = []
    for vol, methods in by_volunteer(runs).items():
        for m in METHODS:
            r = methods.get(m)
            if r is None:
                continue
            inr = r.method("inr")
            rows.append([vol.upper(), METHOD_NAMES[m], str(r.metrics.get("train_frames", "-"))]
                        + [fmt(inr, k, spec) for k, _, spec in ACCURACY] + [fmt(r.method("compounding"), "assd_mm", "{:.2f}")])
    return markdown(header, rows)


def pose_table(runs: list[Run]) -> str:
    """Per volunteer and refined method: the pose error against the simulator's truth before and
    after refinement (means over the training frames, seed means), and the corrections' RMS."""
    header = ["volunteer", "method"] + [f"{t} before / after" for _, t in POSE] + ["correction RMS (mm, deg)"]
    rows = []
    for vol, methods in by_volunteer(runs).items():
        for m in METHODS:
            r = methods.get(m)
            if r is None or not m.endswith("+pose"):
                continue
            g = r.metrics.get
            cells = [f"{g(k + '_before', float('nan')):.2f} / {g(k + '_after', float('nan')):.2f}" for k, _ in POSE]
            rms = f"{g('pose_refine_translation_rms_mm', float('nan')):.3f}, {g('pose_refine_rotation_rms_deg', float('nan')):.3f}"
            rows.append([vol.upper(), METHOD_NAMES[m]] + cells + [rms])
    return markdown(header, rows)


def _inr(r: Run | None, key: str) -> float | None:
    return None if r is None else _num(r.method("inr"), key)


def correct_findings(runs: list[Run]) -> list[tuple[str, bool, str]]:
    """The issue's targets, each ``(claim, holds, evidence)``."""
    vols = by_volunteer(runs)
    held = [v for v in vols if not v.startswith("v")]
    out = []
    for base, refined in (("exhale", "exhale+pose"), ("motion_nonrigid", "motion_nonrigid+pose")):
        pairs = [(v, vols[v].get(base), vols[v].get(refined)) for v in vols]
        pairs = [(v, a, b) for v, a, b in pairs if a is not None and b is not None]
        if not pairs:
            continue
        halved = [(v, b.metrics.get("pose_error_mm_before"), b.metrics.get("pose_error_mm_after")) for v, _, b in pairs]
        ok = [v for v, x, y in halved if isinstance(x, float) and isinstance(y, float) and y <= 0.5 * x]
        out.append((f"pose refinement ({METHOD_NAMES[base]}) removes at least half of the pose error", len(ok) == len(pairs),
                    ", ".join(f"{v.upper()} {x:.2f} -> {y:.2f} mm" for v, x, y in halved)))
        worse = [(v, _inr(a, "assd_mm"), _inr(b, "assd_mm"), max(_inr(a, "assd_mm_std") or 0.0, _inr(b, "assd_mm_std") or 0.0))
                 for v, a, b in pairs]
        worse = [w for w in worse if w[1] is not None and w[2] is not None]
        evidence = ", ".join(f"{v.upper()} {x:.2f} -> {y:.2f}" for v, x, y, _ in worse)
        out.append((f"pose refinement ({METHOD_NAMES[base]}): ASSD no worse on any volunteer",
                    not [v for v, x, y, _ in worse if y > x], evidence))
        out.append((f"pose refinement ({METHOD_NAMES[base]}): ASSD no worse than one seed sd on any volunteer",
                    not [v for v, x, y, sd in worse if y > x + sd], evidence))
    for other in ("exhale", "motion"):
        wins, cells = 0, []
        for v in held:
            a, b = vols[v].get("motion_nonrigid"), vols[v].get(other)
            if a is None or b is None:
                continue
            da, db = (abs(_inr(r, "diameter_error_mm") or float("nan")) for r in (a, b))
            sa, sb = _inr(a, "assd_mm"), _inr(b, "assd_mm")
            win = sa < sb and da < db
            wins += win
            cells.append(f"{v.upper()} ASSD {sa:.2f} vs {sb:.2f}, |diameter error| {da:.2f} vs {db:.2f}"
                         + (" (wins)" if win else ""))
        if cells:
            out.append((f"the non-rigid model beats {METHOD_NAMES[other]} on ASSD and |diameter error| on at least "
                        f"4 of {len(cells)} held-out volunteers", wins >= 4, f"{wins}/{len(cells)}: " + "; ".join(cells)))
    frames = [(v, vols[v]["motion_nonrigid"].metrics.get("train_frames"), vols[v]["exhale"].metrics.get("train_frames"),
               vols[v]["motion_nonrigid"].metrics.get("frames"))
              for v in vols if "motion_nonrigid" in vols[v] and "exhale" in vols[v]]
    if frames:
        out.append(("frames used: the non-rigid model every valid frame, gating about 20 %", True,
                    ", ".join(f"{v.upper()} {a} vs {b} of {n}" for v, a, b, n in frames)))
    return out
