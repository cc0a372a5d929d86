"""The main job as a plain function: sweep -> fit -> sampled volumes -> mesh -> metrics.

``run(cfg, out_dir)`` is what the Hydra entry point calls; tests call it directly.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import time
from pathlib import Path
from typing import Any

import jax
import numpy as np

from inrjax.config import Config, as_dict
from inrjax.data import calibration, synthetic
from inrjax.data.sweeps import load_sweep
from inrjax.inr.data import bounding_box_mm, make_fit_data
from inrjax.inr.loop import run_fit
from inrjax.inr.siren import ModelConfig
from inrjax.inr.train import FitState, Hyper, TrainConfig, make_fit
from inrjax.io import volumes
from inrjax.io.checkpoints import CheckpointStore
from inrjax.io.results import environment, write_json
from inrjax.sampling.coverage import coverage_mask
from inrjax.sampling.grid import Grid, sample_field
from inrjax.types import Mesh, Sweep

log = logging.getLogger(__name__)


@dataclasses.dataclass
class Truth:
    """What the simulator knows and a real sweep does not."""

    radius_mm: float | None = None
    phantom: Any = None


def load_data(cfg: Config) -> tuple[Sweep, Truth]:
    """The sweep named by ``cfg.data`` and whatever ground truth comes with it."""
    d = cfg.data
    if d.kind == "synthetic":
        geom = synthetic.default_geometry(d.width_px, d.height_px)
        phantom = synthetic.TubePhantom(radius_mm=d.radius_mm)
        sweep, phantom = synthetic.tube_sweep(
            num_frames=d.num_frames, length_mm=d.length_mm, geometry=geom, phantom=phantom,
            frame_rate_hz=d.frame_rate_hz, breathing_mm=d.breathing_mm, breathing_period_s=d.breathing_period_s,
        )
        return sweep.validate(), Truth(radius_mm=d.radius_mm, phantom=phantom)
    if d.kind == "npz":
        if not d.path:
            raise ValueError("data.path is required for data=npz")
        return load_sweep(d.path), Truth()
    raise ValueError(f"data.kind={d.kind!r} is not one of: synthetic, npz")


def model_config(cfg: Config, num_classes: int) -> ModelConfig:
    return ModelConfig(num_classes=num_classes, **dataclasses.asdict(cfg.inr))


def train_config(cfg: Config) -> TrainConfig:
    t = dataclasses.asdict(cfg.train)
    t.pop("name")
    return TrainConfig(**t)


def holdout_mask(n: int, every: int) -> np.ndarray:
    """``[n]`` bool, True for frames held out of training (every ``every``-th, not the ends)."""
    mask = np.zeros(n, bool)
    if every > 0:
        mask[every // 2 :: every] = True
        mask[[0, -1]] = False
    return mask


def fingerprint(cfg: Config, sweep: Sweep) -> dict[str, Any]:
    """What a checkpoint must match to be resumed: model, schedule, seed and data identity."""
    h = hashlib.sha256()
    for a in (sweep.frames, sweep.labels, sweep.W_T_I):
        h.update(np.ascontiguousarray(a).tobytes())
    return {"inr": dataclasses.asdict(cfg.inr), "train": dataclasses.asdict(cfg.train), "seed": cfg.seed,
            "data": dataclasses.asdict(cfg.data), "data_sha256": h.hexdigest()}


def equivalent_radius_mm(fg_prob: np.ndarray, grid: Grid, axis: int = 1, level: float = 0.5,
                         trim: float = 0.15) -> np.ndarray:
    """Per slice along ``axis``, the radius of the circle with the area of ``prob > level``.

    The first and last ``trim`` fraction of slices are dropped (the sweep's ends).
    Returns ``[K]`` radii in mm.
    """
    inside = fg_prob > level
    other = [a for a in range(3) if a != axis]
    area = inside.sum(axis=tuple(other)) * grid.spacing_mm[other[0]] * grid.spacing_mm[other[1]]
    k = len(area)
    lo, hi = int(trim * k), int((1 - trim) * k)
    return np.sqrt(area[lo:hi] / np.pi)


def evaluate_holdout(fit_apply, state: FitState, sweep: Sweep, mask: np.ndarray) -> dict[str, float]:
    """Intensity PSNR (peak 1) and label Dice on the held-out frames' in-fan pixels."""
    if not mask.any():
        return {}
    fan = calibration.fan_mask(sweep.geometry)
    pts = synthetic.frame_world_points(sweep.W_T_I[mask], *sweep.image_shape)[:, fan].reshape(-1, 3)
    p = (pts - np.asarray(state.center_mm)) / np.asarray(state.half_extent_mm)
    ip, logits = jax.device_get(jax.jit(fit_apply)(state.params, p.astype(np.float32)))
    target = sweep.frames[mask][:, fan].reshape(-1)
    mse = float(np.mean((ip - target) ** 2))
    lab = sweep.labels[mask][:, fan].reshape(-1) > 0
    pred = logits.argmax(-1) > 0
    dice = 2 * float((pred & lab).sum()) / max(float(pred.sum() + lab.sum()), 1.0)
    return {"holdout_psnr_db": 10 * np.log10(1.0 / max(mse, 1e-12)), "holdout_dice": dice,
            "holdout_frames": int(mask.sum())}


def marching_cubes_mesh(fg_prob: np.ndarray, grid: Grid, level: float) -> Mesh:
    """Surface ``prob = level`` in world mm (scikit-image marching cubes)."""
    from skimage import measure

    if not (fg_prob.min() < level < fg_prob.max()):
        raise ValueError(f"mesh: the label probability never crosses {level} (no aorta found in the field)")
    verts, faces, _, _ = measure.marching_cubes(fg_prob, level=level, spacing=grid.spacing_mm)
    return Mesh(vertices=verts + np.asarray(grid.origin_mm), faces=faces[:, ::-1].astype(np.int64))


def write_mesh(stem: Path, mesh: Mesh) -> None:
    """Write ``stem.ply`` and ``stem.stl`` atomically."""
    from inrjax.io.atomic import atomic_path

    tm = mesh.to_trimesh()
    for ext in ("ply", "stl"):
        with atomic_path(stem.with_suffix(f".{ext}")) as tmp:
            tm.export(tmp, file_type=ext)


def run(cfg: Config, out_dir: str | Path) -> dict[str, Any]:
    """Run the main job and write its outputs into ``out_dir``; returns the metrics."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    write_json(out / "config.json", as_dict(cfg))
    write_json(out / "env.json", environment())

    sweep, truth = load_data(cfg)
    held = holdout_mask(sweep.num_frames, cfg.data.holdout_every)
    train_mask = sweep.valid & ~held
    data = make_fit_data(sweep, train_mask=train_mask)
    mcfg, tcfg = model_config(cfg, sweep.num_classes), train_config(cfg)
    fit = make_fit(mcfg, tcfg, sweep.num_frames, sweep.image_shape)
    store = None
    if cfg.checkpoint:
        ckpt_dir = Path(cfg.resume_from) / "checkpoints" if cfg.resume_from else out / "checkpoints"
        store = CheckpointStore(ckpt_dir, fingerprint(cfg, sweep))
        store.every = tcfg.checkpoint_every
    key = jax.random.fold_in(jax.random.PRNGKey(cfg.seed), 0)
    t0 = time.perf_counter()
    state, history = run_fit(fit, data, key, Hyper.from_config(tcfg), checkpoints=store, progress=cfg.progress)
    fit_s = time.perf_counter() - t0

    metrics: dict[str, Any] = {
        "frames": sweep.num_frames, "train_frames": int(train_mask.sum()), "fit_seconds": fit_s,
        "final_loss": history[-1]["loss"] if history else None,
        "samples_per_s": float(np.median([h["samples_per_s"] for h in history[1:]] or [0.0])),
    }
    metrics.update(evaluate_holdout(fit.apply, state, sweep, held))

    lo, hi = bounding_box_mm(sweep.W_T_I[sweep.valid], calibration.fan_mask(sweep.geometry))
    grid = Grid.covering(lo, hi, cfg.sampling.spacing_mm)
    intensity, probs = sample_field(fit.apply, state.params, state.center_mm, state.half_extent_mm, grid,
                                    cfg.sampling.chunk)
    covered = coverage_mask(sweep.W_T_I[sweep.valid], calibration.fan_mask(sweep.geometry), grid)
    fg = np.where(covered, 1.0 - probs[..., 0], 0.0).astype(np.float32)
    intensity = np.where(covered, intensity, 0.0).astype(np.float32)
    exts = [e for e, on in ((".nii.gz", cfg.sampling.write_nifti), (".mha", cfg.sampling.write_mha)) if on]
    for ext in exts:
        volumes.write_volume(out / f"intensity{ext}", intensity, grid.origin_mm, grid.spacing_mm)
        volumes.write_volume(out / f"label_prob{ext}", fg, grid.origin_mm, grid.spacing_mm)
        volumes.write_volume(out / f"coverage{ext}", covered, grid.origin_mm, grid.spacing_mm)
    metrics["grid_shape"] = list(grid.shape)

    try:
        mesh = marching_cubes_mesh(fg, grid, cfg.mesh.level)
    except ValueError as e:  # a failed fit should not take a whole multirun grid down
        log.warning("%s", e)
        metrics["mesh_error"] = str(e)
    else:
        write_mesh(out / "mesh", mesh)
        metrics.update(mesh_vertices=len(mesh.vertices), mesh_faces=len(mesh.faces))
    if truth.radius_mm is not None:
        r = equivalent_radius_mm(fg, grid)
        metrics.update(radius_true_mm=truth.radius_mm, radius_mean_mm=float(r.mean()),
                       radius_error_mm=float(abs(r.mean() - truth.radius_mm)),
                       radius_max_abs_error_mm=float(np.abs(r - truth.radius_mm).max()))
    metrics["total_seconds"] = time.perf_counter() - t_start
    write_json(out / "metrics.json", metrics)
    write_json(out / "history.json", history)
    return metrics


def summary_table(metrics: dict[str, Any]) -> str:
    """A small aligned text table of the scalar metrics."""
    rows = [(k, v) for k, v in metrics.items() if isinstance(v, (int, float)) and not isinstance(v, bool)]
    width = max(len(k) for k, _ in rows)
    fmt = lambda v: f"{v:.4g}" if isinstance(v, float) else str(v)  # noqa: E731
    return "\n".join(f"  {k:<{width}}  {fmt(v)}" for k, v in rows)
