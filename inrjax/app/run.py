"""The main job as a sequence of stage calls: sweep -> frames -> fit -> sampled volumes -> meshes -> metrics.

``run(cfg, out_dir)`` is what the command line calls; tests call it directly. The config is
resolved before it starts and written once; what the run estimates goes to ``metrics.json``.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from pathlib import Path
from typing import Any

import numpy as np

from inrjax.app.config import Config, as_dict
from inrjax.app.fit import build_fit, checkpoint_store, fingerprint, fit_seeds
from inrjax.baselines.labels import compounded_probability
from inrjax.breathing.selection import breathing_state, holdout_mask, quality_check, select_training_frames
from inrjax.data import calibration, temporal
from inrjax.data.source import load_data
from inrjax.data.sweeps import save_sweep
from inrjax.inr.data import FitData, bounding_box_mm, make_fit_data
from inrjax.inr.diagnostics import correction_metrics, label_head_check, motion_metrics
from inrjax.inr.motion import MotionConfig
from inrjax.inr.motion_start import starting_motion
from inrjax.inr.train import Fit, FitState
from inrjax.io import figures, writers
from inrjax.io.checkpoints import CheckpointStore
from inrjax.io.results import environment, write_json
from inrjax.mesh.extract import extract_mesh
from inrjax.metrics.holdout import equivalent_radius_mm, holdout_scores, predict_held_out
from inrjax.metrics.holdout_images import holdout_image_scores
from inrjax.metrics.pose_error import refined_pose_errors
from inrjax.metrics.scoring import score_methods
from inrjax.metrics.seeds import seed_summary
from inrjax.metrics.truth import truth_max_diameter, truth_probability
from inrjax.report import write_run_report
from inrjax.sampling.coverage import coverage_mask
from inrjax.sampling.fields import sample_seeds
from inrjax.sampling.grid import Grid
from inrjax.types import Sweep, Truth


log = logging.getLogger(__name__)


class RunRefusedError(RuntimeError):
    """The run would overwrite a finished run, or resume from nothing; nothing was written."""


class LabelCollapsedError(RuntimeError):
    """The label head never left the class prior; the run's outputs are written, its exit is non-zero."""


def check_output_dir(cfg: Config, out: Path) -> None:
    """Refuse, before any work, an output folder holding a finished run (without ``overwrite``) and a
    ``resume_from`` that holds no checkpoints (it would train from scratch and look like a resume)."""
    if (out / "metrics.json").exists() and not cfg.overwrite:
        raise RunRefusedError(f"{out} already holds a finished run (metrics.json); use another output folder, "
                              "or overwrite=true to replace it")
    if cfg.resume_from is not None:
        ckpt = Path(cfg.resume_from) / "checkpoints"
        if not Path(cfg.resume_from).is_dir():
            raise RunRefusedError(f"resume_from={cfg.resume_from}: no such run folder")
        if not (ckpt / "fingerprint.json").is_file():
            raise RunRefusedError(f"resume_from={cfg.resume_from}: holds no checkpoints ({ckpt}/fingerprint.json "
                                  "is missing), so there is nothing to resume")


def load_sweep(cfg: Config) -> tuple[Sweep, Truth]:
    """The data stage: a file or the analytic tube, or (``data=sim``) the simulated robot."""
    if cfg.data.kind == "sim":
        from inrjax.app.simulate import sim_settings, simulate  # MuJoCo and the simulator load only for data=sim

        return simulate(cfg.volunteer, sim_settings(cfg), cfg.cache_dir)
    return load_data(cfg.data)


@dataclasses.dataclass
class Prepared:
    """One volunteer's run up to the fit: its sweep, frames, breathing state and fit data."""

    cfg: Config
    out: Path
    t_start: float
    sweep: Sweep
    truth: Truth
    held: np.ndarray
    train_mask: np.ndarray
    labels: np.ndarray
    semantic_weight: np.ndarray
    qc_info: dict[str, Any]
    breath: np.ndarray | None
    motion: MotionConfig | None
    motion_start: dict[str, Any]
    data: FitData
    data_info: dict[str, Any] = dataclasses.field(default_factory=dict)


def prepare(cfg: Config, out_dir: str | Path) -> Prepared:
    """Load the sweep (nothing is written before it loads), write ``config.json`` once, and
    choose the training frames: hold-out, breathing filter, stride, segmentation QC."""
    out = Path(out_dir)
    check_output_dir(cfg, out)
    t_start = time.perf_counter()
    sweep, truth = load_sweep(cfg)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "config.json", as_dict(cfg))
    write_json(out / "env.json", environment())
    if cfg.data.kind == "sim" and cfg.data.save_sweep:
        save_sweep(sweep, out / "sweep.npz")  # reusable with data=npz data.path=...
    held = holdout_mask(sweep.num_frames, cfg.data.holdout_every)
    train_mask = select_training_frames(cfg.breathing, sweep, held)
    labels, semantic_weight, qc_info = quality_check(cfg.qc, sweep, train_mask)
    writers.write_selection(out / "selection.npz", sweep, train_mask, held, semantic_weight)
    train_sweep = sweep.replace(labels=labels)
    breath = breathing_state(cfg.breathing, sweep)
    motion, motion_start = (None, {}) if breath is None else starting_motion(
        cfg.motion, train_sweep, breath, train_mask, truth.motion_w)
    data = make_fit_data(train_sweep, train_mask=train_mask, semantic_weight=semantic_weight, breath_mm=breath)
    data_info = {"time_offset_applied_s": cfg.data.time_offset_s} if cfg.data.time_offset_s else {}
    if cfg.data.estimate_time_offset:  # the residual offset of the sweep as loaded (after time_offset_s)
        data_info.update(temporal.estimate_time_offset(sweep, calibration.data_mask(sweep)))
    return Prepared(cfg, out, t_start, sweep, truth, held, train_mask, labels, semantic_weight, qc_info, breath,
                    motion, motion_start, data, data_info)


def run(cfg: Config, out_dir: str | Path) -> dict[str, Any]:
    """Run the main job and write its outputs into ``out_dir``; returns the metrics.

    Nothing is written until the inputs have loaded.

    Raises:
      RunRefusedError: ``out_dir`` holds a finished run, or ``resume_from`` holds no checkpoints.
      LabelCollapsedError: after writing every output, when the label head collapsed and
        ``allow_label_collapse`` is off.
    """
    p = prepare(cfg, out_dir)
    fit = build_fit(cfg, p.sweep, p.data, p.motion, truth=p.truth)
    store = checkpoint_store(cfg, p.out, fingerprint(cfg, p.sweep, p.motion))
    t0 = time.perf_counter()
    states, history = fit_seeds(cfg, fit, [p.data], [p.motion], store)
    metrics = finish(p, fit, states[0], history, time.perf_counter() - t0, store)
    refuse_collapsed(cfg, p.out, metrics)
    return metrics


def refuse_collapsed(cfg: Config, out: Path, metrics: dict[str, Any]) -> None:
    """Raise :class:`LabelCollapsedError` (outputs already written) unless ``allow_label_collapse``."""
    if metrics.get("label_collapsed") and not cfg.allow_label_collapse:
        raise LabelCollapsedError(f"the label head collapsed to the class prior (label_collapsed in "
                                  f"{out / 'metrics.json'}): no vessel was learned; try a lower train.lr, or "
                                  "allow_label_collapse=true to accept it")


def finish(p: Prepared, fit: Fit, states: list[FitState], history: list[dict[str, Any]], fit_seconds: float,
           store: CheckpointStore | None) -> dict[str, Any]:
    """Everything after the fit, for one volunteer: sampled volumes, meshes, scores, figures,
    ``metrics.json`` and ``history.json``; returns the metrics."""
    cfg, out, sweep, truth, breath = p.cfg, p.out, p.sweep, p.truth, p.breath
    train_mask, labels = p.train_mask, p.labels
    metrics: dict[str, Any] = {
        "frames": sweep.num_frames, "train_frames": int(train_mask.sum()), "fit_seconds": fit_seconds,
        "final_loss": history[-1]["loss"] if history else None,
        "samples_per_s": float(np.median([h["samples_per_s"] for h in history[1:]] or [0.0])), **p.qc_info,
        **p.data_info,
    }
    if store is not None and store.restored_step:  # fit_seconds then leaves out the chunks before
        metrics.update(resumed_from=str(store.directory), resumed_after_chunk=store.restored_step)
    if cfg.train.keep != "last":  # which epoch's (or step's) parameters the field is, seed 0's
        kept_step = int(states[0].kept_step)
        metrics.update(kept_loss=float(states[0].kept_loss),
                       **({"kept_epoch": kept_step // sweep.num_frames} if cfg.train.batch == "slice"
                          else {"kept_step": kept_step}))
    fan = calibration.data_mask(sweep)
    metrics.update(label_head_check(history, labels, train_mask, p.semantic_weight, fan))
    # each seed's poses as its corrections (pose refinement, breathing) imply
    poses = [fit.corrections.corrected_poses(st.kept_params, p.data, sweep.W_T_I) for st in states]
    # each seed's field at the held-out frames, once: scored here and, as images, against compounding below
    held_fields = [predict_held_out(fit.apply, st, sweep, p.held, W) if p.held.any() else None
                   for st, W in zip(states, poses)]
    metrics.update(seed_summary([holdout_scores(sweep, p.held, *f) if f else {} for f in held_fields]))
    if breath is not None:
        metrics.update(motion_metrics(states, breath, train_mask, truth.motion_w))
    metrics.update(correction_metrics(fit, states, p.data, train_mask))
    if fit.corrections.pose is not None and truth.W_T_I is not None:  # the refined poses against the truth
        metrics.update(refined_pose_errors(fit, states, p.data, sweep, truth.W_T_I, train_mask))
    metrics.update(p.motion_start)

    # Sample: the canonical (exhale) field is supported where the corrected frames lie (seed 0's
    # correction); compounding of the same frames uses the same corrected poses.
    ref_W_T_I = poses[0]
    lo, hi = bounding_box_mm(ref_W_T_I[train_mask], fan)
    grid = Grid.covering(lo, hi, cfg.sampling.spacing_mm)
    covered = coverage_mask(ref_W_T_I[train_mask], fan, grid)
    intensity, fgs = sample_seeds(cfg.sampling, fit.apply, states, grid, covered)
    volumes = dict(nifti=cfg.sampling.write_nifti, mha=cfg.sampling.write_mha)
    writers.write_volumes(out, grid, **volumes, intensity=intensity, label_prob=fgs[0], coverage=covered)
    metrics["grid_shape"] = list(grid.shape)
    if truth.radius_mm is not None:
        r = equivalent_radius_mm(fgs[0], grid.spacing_mm)
        metrics.update(radius_true_mm=truth.radius_mm, radius_mean_mm=float(r.mean()),
                       radius_error_mm=float(abs(r.mean() - truth.radius_mm)),
                       radius_max_abs_error_mm=float(np.abs(r - truth.radius_mm).max()))

    # Truth, baseline, meshes and scores.
    truth_mesh, truth_diameter = None, None
    truth_prob = truth_probability(truth, grid, covered)
    if truth_prob is not None:
        truth_mesh, _ = extract_mesh(cfg.mesh, truth_prob, grid, method="cubes")
        writers.write_mesh(out / "truth_mesh", truth_mesh)
        truth_diameter, at_end = truth_max_diameter(truth_mesh)
        metrics.update(truth_max_diameter_imaged_mm=truth_diameter, truth_max_diameter_imaged_at_end=at_end,
                       truth_max_diameter_mm=truth.max_diameter_mm)
    compounded = None
    if cfg.baseline.enabled:
        compounded = compounded_probability(cfg.baseline, sweep.replace(W_T_I=ref_W_T_I), labels, train_mask, grid)
        writers.write_volumes(out, grid, **volumes, compounding_label_prob=compounded)
    if cfg.sampling.write_npz:
        writers.write_fields(out / "fields.npz", grid, fgs, compounded, covered, intensity, truth_prob)
    if labels[train_mask].any():  # a mesh from the labels whenever masks exist
        scores, meshes = score_methods(cfg.mesh, cfg.metrics, grid, fgs, compounded, truth_mesh, truth_diameter,
                                       compounding_mesh_method=cfg.baseline.mesh_method)
        for stem, mesh in meshes.items():
            writers.write_mesh(out / stem, mesh)
        metrics.update(scores)
    else:
        metrics["mesh_skipped"] = "the sweep has no masks (labels all background): no surface to mesh"
    if cfg.baseline.enabled and p.held.any():  # held-out frames as images: the INR against compounding resliced
        images = holdout_image_scores(sweep, train_mask, p.held, poses[0], [f[0] for f in held_fields])
        for method, values in images.items():
            metrics.setdefault("methods", {}).setdefault(method, {}).update(values)

    # Figures and the record.
    if sweep.trajectory is not None:
        figures.trajectory_figure(out / "trajectory.png", sweep.timestamps, sweep.trajectory[:, 2], train_mask,
                                  sweep.force)
    sections = {"truth": truth_prob} if truth_prob is not None else {}
    sections["inr"] = fgs[0]
    if compounded is not None:
        sections["compounding"] = compounded
    figures.section_figure(out / "section.png", sections, grid.spacing_mm)
    metrics["total_seconds"] = time.perf_counter() - p.t_start
    write_json(out / "metrics.json", metrics)
    write_json(out / "history.json", history)
    try:
        write_run_report(out)
    except ImportError as e:  # plotly absent (the GPU machine): the run's files stand, rebuild it elsewhere
        log.warning("report.html not written (%s): python -m inrjax.report %s", e, out)
    return metrics
