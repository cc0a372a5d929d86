"""The fit stage as the run calls it: the compiled fit from the configs, its checkpoint store,
and ``seeds`` fits vmapped in one program."""

from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from inrjax.app.config import Config
from inrjax.inr.data import FitData, stack_fit_data
from inrjax.inr.loop import run_fit
from inrjax.inr.motion import MotionConfig
from inrjax.inr.sharding import volunteer_mesh
from inrjax.inr.train import Fit, FitState, Hyper, make_fit
from inrjax.io.checkpoints import CheckpointStore
from inrjax.types import Sweep, Truth


def build_fit(cfg: Config, sweep: Sweep, data: FitData, motion: MotionConfig | None, num_frames: int | None = None,
              truth: Truth | None = None) -> Fit:
    """The compiled fit of ``cfg.inr`` and ``cfg.train`` for ``sweep`` (``motion``: ``breathing=motion``'s
    correction as it starts, else None; ``num_frames``: a cohort's padded frame count; ``truth``:
    the simulator's, for the breathing oracle ``motion.field_from_truth``)."""
    model = dataclasses.replace(cfg.inr, num_classes=sweep.num_classes)
    truth_map = None
    if motion is not None and motion.field_from_truth:
        if truth is None or truth.breathing_map is None:
            raise ValueError("motion.field_from_truth: this sweep has no true breathing map (data=sim only)")
        truth_map = truth.breathing_map
    # Paper batches: only the in-fan pixels of a slice carry loss, so evaluate just those
    # (same loss, ~2/3 of the work for a convex probe).
    return make_fit(model, cfg.train, num_frames or sweep.num_frames, sweep.image_shape,
                    pixels_per_slice=int(data.num_pixels) if cfg.train.batch == "slice" else None, motion=motion,
                    truth_map=truth_map)


def fingerprint(cfg: Config, sweep: Sweep, motion: MotionConfig | None) -> dict[str, Any]:
    """What a checkpoint must match to be resumed: model, schedule, seed and data identity
    (and, for ``breathing=motion``, the correction's settings as the fit starts: its params are in
    the state)."""
    h = hashlib.sha256()
    for a in (sweep.frames, sweep.labels, sweep.W_T_I):
        h.update(np.ascontiguousarray(a).tobytes())
    if sweep.pixel_mask is not None:  # the pixels the fit trains on (a PLUS config's fan)
        h.update(np.ascontiguousarray(sweep.pixel_mask).tobytes())
    out = {"inr": dataclasses.asdict(cfg.inr), "train": dataclasses.asdict(cfg.train), "seed": cfg.seed,
           "seeds": cfg.seeds, "data": dataclasses.asdict(cfg.data), "data_sha256": h.hexdigest()}
    if motion is not None:
        out["breathing"] = dataclasses.asdict(cfg.breathing)
        out["motion"] = dataclasses.asdict(motion)
    return out


def checkpoint_store(cfg: Config, out: Path, fingerprint: dict[str, Any]) -> CheckpointStore | None:
    """The store the fit saves to (``resume_from``'s when resuming), or None with ``checkpoint=false``."""
    if not cfg.checkpoint:
        return None
    directory = Path(cfg.resume_from) / "checkpoints" if cfg.resume_from else out / "checkpoints"
    return CheckpointStore(directory, fingerprint, every=cfg.train.checkpoint_every)


def fit_seeds(cfg: Config, fit: Fit, datas: list[FitData], motions: list[MotionConfig | None],
              store: CheckpointStore | None) -> tuple[list[list[FitState]], list[dict[str, Any]]]:
    """Fit ``cfg.seeds`` INRs (seeds ``cfg.seed``, ``cfg.seed + 1``, ...) of each volunteer's
    ``datas[v]``, all vmapped in one program (one volunteer, one seed: a plain fit), sharded
    over the devices when several are visible.

    Every volunteer's seed ``s`` starts from the key a single run of it would use, so a
    cohort's fits equal its volunteers' single runs (to float rounding of the padded batch).
    Returns ``states[v][s]`` and the chunk history (the mean over all fits).
    """
    seeds, volunteers = cfg.seeds, len(datas)
    keys = [jax.random.fold_in(jax.random.PRNGKey(cfg.seed + s), 0) for s in range(seeds)]
    run = dict(checkpoints=store, progress=cfg.progress)
    if seeds * volunteers == 1:
        state, history = run_fit(fit, datas[0], keys[0], Hyper.from_config(cfg.train, motions[0], cfg.inr.pose_refine),
                                 **run)
        return [[state]], history
    hypers = [Hyper.from_config(cfg.train, m, cfg.inr.pose_refine) for m in motions for _ in range(seeds)]
    stacked = jax.tree.map(lambda *x: jnp.stack(x), *hypers)
    data = stack_fit_data([d for d in datas for _ in range(seeds)])
    # several devices: the fits are sharded over them (padded to a multiple of the device count)
    mesh = volunteer_mesh() if jax.device_count() > 1 else None
    state, history = run_fit(fit, data, jnp.stack(keys * volunteers), stacked, cohort=True, mesh=mesh, **run)
    return [[jax.tree.map(lambda x, i=v * seeds + s: x[i], state) for s in range(seeds)]
            for v in range(volunteers)], history
