"""Re-mesh and re-score finished runs from their saved fields, without fitting again.

    python -m experiments.rescore RUN_OR_MULTIRUN_DIR [...] -- mesh.method=paper baseline.mesh_method=cubes

Reads each run's ``fields.npz`` (label volumes and grid), ``truth_mesh.ply`` (whose diameter is
measured again) and ``config.json``; applies the dotted overrides to the run's config; writes the new meshes,
``metrics.json`` (the previous methods kept under ``methods_before_rescore``) and
``config.json``, all atomically. Used when the fit ran on a machine without the meshing
libraries (the GPU machine has no pymeshlab): fit there with ``mesh=cubes``, re-mesh here.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import yaml

from experiments.results import find_runs
from inrjax.app.config import as_dict, to_typed
from inrjax.grid import Grid
from inrjax.io.results import write_json
from inrjax.io import writers
from inrjax.metrics.scoring import score_methods
from inrjax.metrics.truth import truth_max_diameter
from inrjax.types import Mesh


# What a re-score can change: the meshing and scoring of the saved volumes. Anything else (the
# sampling, the fit, the compounding itself) made those volumes, so config.json would claim a
# setting they were not made with.
RESCORABLE = ("mesh.", "metrics.", "baseline.mesh_method", "baseline.enabled")


def apply_overrides(cfg: dict, overrides: list[str]) -> dict:
    """``key.sub=value`` strings (values parsed as YAML) applied to a nested dict, in place.

    A key may be one the run's config predates, if today's schema has it. Only the keys in
    ``RESCORABLE`` are accepted: the saved fields cannot show any other change.
    """
    from inrjax.app.config import Config

    schema = as_dict(Config())
    for o in overrides:
        key, sep, value = o.partition("=")
        if not sep:
            raise ValueError(f"override {o!r}: expected key=value")
        if not any(key == r or (r.endswith(".") and key.startswith(r)) for r in RESCORABLE):
            hint = (" (sampling the field again needs its parameters: rerun with checkpoint=true, "
                    "then resume_from=<run> with the new sampling.*)") if key.startswith("sampling.") else ""
            raise ValueError(f"override {o!r}: a re-score only re-meshes and re-scores the saved volumes; it "
                             f"can change {', '.join(RESCORABLE)}, not {key!r}{hint}")
        node, known = cfg, schema
        *parents, leaf = key.split(".")
        for k in parents:
            if not isinstance(node.get(k), dict):
                raise ValueError(f"override {o!r}: {k!r} is not a config section")
            node, known = node[k], (known or {}).get(k) if isinstance(known, dict) else None
        if leaf not in node and not (isinstance(known, dict) and leaf in known):
            raise ValueError(f"override {o!r}: unknown key {leaf!r}")
        node[leaf] = yaml.safe_load(value)
    return cfg


def rescore(run_dir: Path, overrides: list[str]) -> dict:
    """Re-mesh and score one run; returns its new metrics."""
    import trimesh

    fields = run_dir / "fields.npz"
    if not fields.exists():
        raise FileNotFoundError(f"{run_dir}: no fields.npz (run with sampling.write_npz=true)")
    cfg = to_typed(apply_overrides(json.loads((run_dir / "config.json").read_text()), overrides))
    metrics = json.loads((run_dir / "metrics.json").read_text())
    with np.load(fields) as z:
        inr = [p.astype(np.float32) for p in z["inr"]]
        comp = z["compounding"].astype(np.float32) if "compounding" in z.files else None
        grid = Grid(origin_mm=tuple(z["origin_mm"].tolist()), spacing_mm=tuple(z["spacing_mm"].tolist()),
                    shape=inr[0].shape)
    truth_path = run_dir / "truth_mesh.ply"
    truth = Mesh.from_trimesh(trimesh.load(truth_path)) if truth_path.exists() else None
    truth_diameter = metrics.get("truth_max_diameter_imaged_mm")
    if truth is not None:  # measured again: the diameter measure may have changed since the run
        truth_diameter, at_end = truth_max_diameter(truth)
        metrics.update(truth_max_diameter_imaged_mm=truth_diameter, truth_max_diameter_imaged_at_end=at_end)
    new, meshes = score_methods(cfg.mesh, cfg.metrics, grid, inr, comp if cfg.baseline.enabled else None, truth,
                                truth_diameter, compounding_mesh_method=cfg.baseline.mesh_method)
    for stem, mesh in meshes.items():
        writers.write_mesh(run_dir / stem, mesh)
    metrics.setdefault("methods_before_rescore", metrics.get("methods"))
    metrics.update(new)
    metrics["rescored_with"] = overrides
    write_json(run_dir / "metrics.json", metrics)
    write_json(run_dir / "config.json", as_dict(cfg))
    return metrics


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    dirs, overrides = (argv[: argv.index("--")], argv[argv.index("--") + 1:]) if "--" in argv else (argv, [])
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+")
    a = ap.parse_args(dirs)
    for run in find_runs(*a.runs):
        m = rescore(run.path, overrides)
        print(run.path, {k: {q: m["methods"][k].get(q) for q in ("laplacian_mean_mm", "assd_mm")}
                         for k in m["methods"]})
    return 0


if __name__ == "__main__":
    sys.exit(main())
