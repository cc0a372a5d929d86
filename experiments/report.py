"""Rebuild every experiment page's tables and every figure from the newest multiruns.

    python -m experiments.report [--root multirun] [--pages results/experiments] [--figures results/figures]

For each experiment with a finished run under ``<root>/<experiment>/`` (the newest directory
holding ``metrics.json`` files), writes its table into the block of that name on its page,
``<pages>/<experiment>.md`` (the variants below go to the page of the experiment they ran), and
its figures as PNGs. Experiments never run are skipped and listed. Reads results files only.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from experiments import tables
from experiments.figures import ablations, bars, motion, renders, trajectory

TABLE1_LIKE = ("table1", "table1_paper", "table1_learned")
# experiments with a table and no figure: name -> experiments.tables kind and its options
TABLE_ONLY = {"perfect_masks": ["table1"], "select_encoding": ["selection"],
              "select_slab": ["selection", "--key", "train.slab_mm"], "ablate_world": ["ablate_world"],
              "correct_world": ["correct_world"]}
ABLATIONS = ("ablate_encoding", "ablate_size", "ablate_stride", "ablate_window", "ablate_qc", "ablate_mesh",
             "ablate_budget", "ablate_slab")


# motion_vs_gating variants: page block (= multirun folder) -> the command that made them
MOTION_EXTRA = {
    "motion_vs_gating_heldout": "python -m inrjax -m experiment=motion_vs_gating volunteer=random "
                                "volunteer.seed=S volunteer.name=sS breathing=motion,exhale   # S = 7, 8, 11",
    "motion_vs_gating_heldout2": "python -m inrjax -m experiment=motion_vs_gating volunteer=random "
                                 "volunteer.seed=S volunteer.name=sS breathing=motion,exhale "
                                 "hydra.sweep.dir=multirun/motion_vs_gating_heldout2/sS   # S = 12, ..., 19",
    "motion_vs_gating_long": "python -m inrjax -m experiment=motion_vs_gating sim.n_frames=800 "
                             "hydra.sweep.dir=multirun/motion_vs_gating_long/final",
}


# Table I sensitivity checks (4x the `fast` preset's steps; 8 fit seeds; a 4 ms physics step), not presets: block -> command
TABLE1_EXTRA = {
    "table1_learned_steps4000": "python -m inrjax -m experiment=table1_learned train.steps=4000 "
                                "train.slab_mm=0 hydra.sweep.dir=multirun/table1_learned_steps4000/s9",
    "table1_steps4000": "python -m inrjax -m experiment=table1 train.steps=4000 "
                        "train.slab_mm=0 hydra.sweep.dir=multirun/table1_steps4000/s9",
    # 8 fit seeds instead of 3: is a cell's INR-vs-compounding ASSD gap larger than the seed spread?
    "table1_seeds8": "python -m inrjax -m experiment=table1 seeds=8 volunteer=V "
                     "hydra.sweep.dir=multirun/table1_seeds8/V   # V = v1, v2",
    "table1_learned_seeds8": "python -m inrjax -m experiment=table1_learned seeds=8 volunteer=V "
                             "hydra.sweep.dir=multirun/table1_learned_seeds8/V   # V = v1, v2",
    # the paper preset at the 2026-12-15 (b97717b) settings (the experiment's defaults before 2026-12-15 (7c6a204))
    "table1_paper_lr1e-4": "python -m inrjax -m experiment=table1_paper train.lr=1e-4 train.grad_clip_norm=0 "
                           "train.lr_final_factor=1 train.keep=last sampling.supersample=1",
    # the paper preset's 2026-12-16 (1b74aa3) fits read at voxel centres (before supersample=3 was its setting)
    "table1_paper_ss1": "python -m inrjax -m experiment=table1_paper sampling.supersample=1 "
                        "hydra.sweep.dir=multirun/table1_paper_ss1/s18",
    # the 2026-12-15 (7c6a204) free cells (supersample=1, and the code of then: c09e168)
    "table1_paper_s15": "python -m inrjax -m experiment=table1_paper scan=free sampling.supersample=1",
    # the paper preset on 2 mm / 4 mm slabs (2026-12-16, 4059688): every training point moved off its plane
    # by U(-slab/2, slab/2) along the frame normal, against the stripes between exhale bundles
    "table1_paper_slab2": "python -m inrjax -m experiment=table1_paper train.slab_mm=2.0 "
                          "sampling.supersample=1 hydra.sweep.dir=multirun/table1_paper_slab2/s16",
    "table1_paper_slab4": "python -m inrjax -m experiment=table1_paper scan=free train.slab_mm=4.0 "
                          "sampling.supersample=1 hydra.sweep.dir=multirun/table1_paper_slab4/s16",
    # the robot loop at a 4 ms physics step (configs/sim/fast_physics.yaml): other sweeps
    "table1_fast_physics": "python -m inrjax -m experiment=table1 sim=fast_physics "
                           "hydra.sweep.dir=multirun/table1_fast_physics/s11",
}


def newest_run(root: Path, experiment: str) -> Path | None:
    """The newest directory under ``root/experiment`` that holds finished jobs, if any."""
    base = root / experiment
    if not base.exists():
        return None
    cands = [d for d in base.iterdir() if d.is_dir() and any(d.rglob("metrics.json"))]
    return max(cands, key=lambda d: max(m.stat().st_mtime for m in d.rglob("metrics.json"))) if cands else None


def extra_blocks(kind: str, blocks: dict[str, str], root: Path, pages: Path) -> list[str]:
    """Write a ``kind`` table of every multirun under ``root/<block>`` (all, not the newest) into
    the block of that name on its experiment's page, quoting its command; returns the blocks written."""
    done = []
    for name, command in blocks.items():
        d = root / name
        if d.exists() and any(d.rglob("metrics.json")):
            tables.main([kind, str(d), "--name", name, "--pages", str(pages), "--command", command])
            done.append(name)
    return done


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--root", type=Path, default=Path("multirun"))
    ap.add_argument("--pages", type=Path, default=tables.PAGES, help="folder of the experiments' pages")
    ap.add_argument("--figures", type=Path, default=Path("results/figures"))
    a = ap.parse_args(argv)
    done, skipped = [], []
    nc = newest_run(a.root, "no_compensation")
    for exp in TABLE1_LIKE:
        d = newest_run(a.root, exp)
        if d is None:
            skipped.append(exp)
            continue
        args = ["table1", str(d), "--name", exp, "--pages", str(a.pages),
                "--command", f"python -m inrjax -m experiment={exp}"]
        if nc is not None and exp == "table1":
            args[2:2] = ["--no-comp", str(nc)]
        tables.main(args)
        trajectory.main([str(d), "--out", str(a.figures / f"{exp}_trajectory.png")])
        renders.main([str(d), "--out", str(a.figures / f"{exp}_renders.png")])
        bars.main([str(d), "--out", str(a.figures / f"{exp}_bars.png")])
        done.append(exp)
    done += extra_blocks("table1", TABLE1_EXTRA, a.root, a.pages)
    if nc is not None:
        t1 = newest_run(a.root, "table1")
        tables.main(["no_compensation", str(nc), "--pages", str(a.pages),
                     "--command", "python -m inrjax -m experiment=no_compensation"]
                    + (["--table1", str(t1)] if t1 else []))
        done.append("no_compensation")
    else:
        skipped.append("no_compensation")
    d = newest_run(a.root, "motion_vs_gating")
    if d is None:
        skipped.append("motion_vs_gating")
    else:
        tables.main(["motion_vs_gating", str(d), "--pages", str(a.pages),
                     "--command", "python -m inrjax -m experiment=motion_vs_gating"])
        motion.main([str(d), "--out", str(a.figures / "motion_vs_gating.png")])
        done.append("motion_vs_gating")
    done += extra_blocks("motion_vs_gating", MOTION_EXTRA, a.root, a.pages)
    for exp in ABLATIONS:
        d = newest_run(a.root, exp)
        if d is None:
            skipped.append(exp)
            continue
        tables.main(["ablation", str(d), "--name", exp, "--pages", str(a.pages),
                     "--command", f"python -m inrjax -m experiment={exp}"])
        ablations.main([str(d), "--out", str(a.figures / f"{exp}.png")])
        done.append(exp)
    for exp, (kind, *options) in TABLE_ONLY.items():
        d = newest_run(a.root, exp)
        if d is None:
            skipped.append(exp)
            continue
        tables.main([kind, str(d), *options, "--name", exp, "--pages", str(a.pages),
                     "--command", f"python -m inrjax -m experiment={exp}"])
        done.append(exp)
    print(f"\nreport: wrote {', '.join(done) or 'nothing'}; not run yet: {', '.join(skipped) or 'none'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
