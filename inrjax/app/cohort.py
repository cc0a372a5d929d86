"""A run of several volunteers (``volunteers=[v1,v2,r1]``): each simulated and prepared as its own
run, all their INRs fitted as one ``jit(vmap(fit))``, then each sampled, meshed and scored.

Outputs: ``<out>/<volunteer>/`` holds what a single run of that volunteer writes (its
``config.json`` is that run's config), ``<out>/cohort.json`` the fit's shared facts and every
volunteer's metrics, and ``<out>/summary.md`` one table, a row per volunteer.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Any

from inrjax.app.config import Config
from inrjax.app.fit import build_fit, checkpoint_store, fingerprint, fit_seeds
from inrjax.app.run import Prepared, check_output_dir, finish, prepare, refuse_collapsed
from inrjax.app.summary import cohort_table
from inrjax.io.atomic import write_text
from inrjax.io.results import write_json
from inrjax.settings import SettingError

def check_compatible(names: list[str], preps: list[Prepared]) -> None:
    """One compiled fit serves every volunteer only if what it is compiled for agrees: image
    shape, in-fan pixel count (one probe) and the motion correction's starting settings."""
    first = preps[0]
    for name, p in zip(names[1:], preps[1:]):
        for what, a, b in (("image shape", p.sweep.image_shape, first.sweep.image_shape),
                           ("in-fan pixels per frame", int(p.data.num_pixels), int(first.data.num_pixels)),
                           ("motion correction as it starts", p.motion, first.motion)):
            if a != b:
                raise SettingError(f"volunteers: {name}'s {what} ({a}) differs from {names[0]}'s ({b}), so one "
                                   "compiled fit cannot serve both; run them as separate jobs (--multirun volunteer=...)")


def run_cohort(cfgs: list[Config], names: list[str], out_dir: str | Path) -> dict[str, dict[str, Any]]:
    """Run every volunteer's job of ``cfgs`` (one config each, as its single run would have) with
    one fit for all; returns ``{name: metrics}``."""
    out = Path(out_dir)
    for cfg, name in zip(cfgs, names):  # every folder before any is written
        check_output_dir(cfg, out / name)
    preps = [prepare(cfg, out / name) for cfg, name in zip(cfgs, names)]
    check_compatible(names, preps)
    cfg, p0 = cfgs[0], preps[0]
    num_frames = max(p.sweep.num_frames for p in preps)
    if p0.motion is not None and p0.motion.field_from_truth and len(preps) > 1:
        raise SettingError("volunteers: motion.field_from_truth maps by each volunteer's own true breathing, "
                           "so one compiled fit cannot serve several; run them as separate jobs")
    fit = build_fit(cfg, p0.sweep, p0.data, p0.motion, num_frames=num_frames, truth=p0.truth)
    store = checkpoint_store(cfg, out, {n: fingerprint(c, p.sweep, p.motion) for n, c, p in zip(names, cfgs, preps)})
    t0 = time.perf_counter()
    states, history = fit_seeds(cfg, fit, [p.data for p in preps], [p.motion for p in preps], store)
    fit_seconds = time.perf_counter() - t0
    metrics = {name: finish(p, fit, st, history, fit_seconds, store) for name, p, st in zip(names, preps, states)}
    write_json(out / "cohort.json", {"volunteers": names, "fit_seconds": fit_seconds, "padded_frames": num_frames,
                                     "fits": len(names) * cfg.seeds, "metrics": metrics})
    write_text(out / "summary.md", cohort_table(metrics))
    for c, name in zip(cfgs, names):
        refuse_collapsed(c, out / name, metrics[name])
    return metrics


def single_configs(cfg: Config, names: list[str], compose_one) -> list[Config]:
    """Each volunteer's config: ``compose_one(name)`` (the run's overrides with ``volunteer=name``),
    checked to differ from ``cfg`` only in its volunteer."""
    out = []
    for name in names:
        c = compose_one(name)
        if dataclasses.replace(c, volunteer=None, volunteers=None) != dataclasses.replace(cfg, volunteer=None,
                                                                                         volunteers=None):
            raise SettingError(f"volunteers: volunteer={name} changes more than the volunteer (its preset sets "
                               "other groups); run it as a separate job")
        out.append(c)
    return out
