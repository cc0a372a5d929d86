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
import jax.numpy as jnp
import numpy as np

from inrjax.config import Config, as_dict
from inrjax.data import calibration, synthetic
from inrjax.data.sweeps import load_sweep
from inrjax.inr.data import bounding_box_mm, make_fit_data
from inrjax.inr import motion as motion_lib
from inrjax.inr.loop import run_fit
from inrjax.inr.siren import ModelConfig
from inrjax.inr.train import FitState, Hyper, TrainConfig, make_fit
from inrjax.io import volumes
from inrjax.io.atomic import write_npz
from inrjax.io.checkpoints import CheckpointStore
from inrjax.io.results import environment, write_json
from inrjax.metrics.agreement import MIN_AGREEMENT_DICE, seed_agreement_dice
from inrjax.sampling.coverage import coverage_mask
from inrjax.sampling.grid import Grid, evaluate_points, sample_field
from inrjax.types import Mesh, Sweep

log = logging.getLogger(__name__)


@dataclasses.dataclass
class Truth:
    """What the simulator knows and a real sweep does not."""

    radius_mm: float | None = None
    phantom: Any = None
    sdf: Any = None  # callable: world points [..., 3] mm -> signed distance to the aorta wall, mm
    max_diameter_mm: float | None = None
    motion_w: Any = None  # [3]: anatomy displacement per mm of skin breathing displacement, world frame


def load_data(cfg: Config) -> tuple[Sweep, Truth]:
    """The sweep named by ``cfg.data`` and whatever ground truth comes with it."""
    d = cfg.data
    if d.kind == "synthetic":
        geom = synthetic.default_geometry(d.width_px, d.height_px)
        phantom = synthetic.TubePhantom(radius_mm=d.radius_mm)
        sweep, phantom = synthetic.tube_sweep(
            num_frames=d.num_frames, length_mm=d.length_mm, geometry=geom, phantom=phantom,
            frame_rate_hz=d.frame_rate_hz, breathing_mm=d.breathing_mm, breathing_period_s=d.breathing_period_s,
            motion_w=tuple(d.breathing_w),
        )
        return sweep.validate(), Truth(radius_mm=d.radius_mm, phantom=phantom, sdf=phantom.signed_distance,
                                       max_diameter_mm=2 * d.radius_mm, motion_w=list(map(float, d.breathing_w)))
    if d.kind == "npz":
        if not d.path:
            raise ValueError("data.path is required for data=npz")
        return load_sweep(d.path), Truth()
    if d.kind == "sim":
        return simulate(cfg)
    if d.kind == "plus":
        from inrjax.data.plus import read_plus_sweep

        if not d.path:
            raise ValueError("data.path (a PLUS .igs.mha/.seq.mha/.seq.nrrd) is required for data=plus")
        return read_plus_sweep(d.path, d.plus_config), Truth()
    raise ValueError(f"data.kind={d.kind!r} is not one of: synthetic, npz, plus")


def rollout_inputs(cfg: Config):
    """``(volunteer, RolloutConfig, key, mode)`` of the robotic sweep that :func:`simulate`
    runs for ``cfg`` (also for tools that re-run it with its frame log: experiments.mask_error)."""
    from inrjax.metrics.diameter import max_diameter
    from sim.anatomy import volunteers
    from sim.robot.config import RolloutConfig

    v = volunteers.build(cfg.volunteer, measure=max_diameter)  # parametric preset or CT label map
    rcfg = RolloutConfig.from_dict(dict(cfg.sim or {}))
    key = jax.random.fold_in(jax.random.PRNGKey(v.seed), 2)
    mode = (dict(cfg.volunteer or {}).get("breathing") or {}).get("mode", "free")
    return v, rcfg, key, mode


def simulate(cfg: Config) -> tuple[Sweep, Truth]:
    """Simulate a sweep of ``cfg.volunteer`` with the robot loop of ``cfg.sim`` (see ``sim/``).

    The ground truth is the volunteer's aorta at rest (exhale), in the world frame W.
    """
    import sim
    from sim.robot import model as robot
    from sim.robot import rollout

    v, rcfg, key, mode = rollout_inputs(cfg)
    sim_cfg = dict(cfg.sim or {})

    def roll():
        # host loop on every backend: one compiled frame step serves any n_frames (a breath-hold
        # scan is longer) and every volunteer; one sweep gains nothing from a whole-scan program
        return rollout.rollout_sweep(rcfg, v.vol, v.breath, key, metadata={"volunteer": v.name, "mode": mode},
                                     host_loop=True)[0]

    from inrjax.data.cache import cache_key, cached_sweep, file_digest, source_digest

    inputs = {"volunteer": cfg.volunteer, "sim": sim_cfg}
    if (cfg.volunteer or {}).get("path"):  # a label map: its bytes, not just its name
        inputs["volunteer_file"] = file_digest(cfg.volunteer["path"])
    ckey = cache_key(inputs, source_digest(Path(sim.__file__).parent))
    sweep, hit = cached_sweep(cfg.cache_dir, ckey, roll)
    if hit:
        log.info("simulated sweep from the cache (%s)", ckey)
    patient_T_W = np.linalg.inv(robot.W_T_PATIENT_MM)

    def sdf(points_w):
        pts = np.asarray(points_w, np.float64)
        return v.sdf(pts @ patient_T_W[:3, :3].T + patient_T_W[:3, 3])

    # sim.breathing: the anatomy moves by d(t) (0, -cc_per_ap, ap_fraction) in the patient frame
    b = v.breath
    w_patient = np.array([0.0, -float(b.cc_per_ap), float(b.ap_fraction)])
    w_world = robot.W_T_PATIENT_MM[:3, :3] @ w_patient
    return sweep.validate(), Truth(phantom=v.vol, sdf=sdf, max_diameter_mm=v.max_diameter_mm,
                                   motion_w=[float(x) for x in w_world])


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


def motion_config(cfg: Config) -> motion_lib.MotionConfig | None:
    """The breathing correction of ``breathing=motion`` (``None`` in every other mode)."""
    b = cfg.breathing
    if b.mode != "motion":
        return None
    return motion_lib.MotionConfig(residual=b.motion_residual, lr_scale=b.motion_lr_scale, l2=b.motion_l2,
                                   smooth=b.motion_smooth, warmup=b.motion_warmup, register=b.motion_register,
                                   reference_mm=b.motion_reference_mm,
                                   init_w=None if b.motion_init_w is None else tuple(map(float, b.motion_init_w)),
                                   hold_axis=None if b.motion_hold_axis is None else tuple(map(float, b.motion_hold_axis)),
                                   w_lr_scale=b.motion_w_lr_scale, w_prior=b.motion_w_prior)


def oracle_motion(cfg: Config, truth: Truth) -> Config:
    """``cfg`` with the breathing correction's ``w`` fixed at the simulator's truth (an upper
    bound for the learned correction: ``motion_w_from_truth``); residuals off, lr 0."""
    if truth.motion_w is None:
        raise ValueError("breathing.motion_w_from_truth: this sweep has no true motion (simulated sweeps only)")
    b = dataclasses.replace(cfg.breathing, motion_init_w=[float(x) for x in truth.motion_w], motion_lr_scale=0.0,
                            motion_residual=False, motion_warmup=0.0, motion_register=0.0)
    return dataclasses.replace(cfg, breathing=b)


def start_along_vessel(cfg: Config, sweep: Sweep, breath_mm: np.ndarray, train_mask: np.ndarray):
    """``(cfg, estimate)``: the motion model's starting ``w`` (along the sweep axis and along AP)
    estimated from the images (:mod:`inrjax.breathing.along_vessel`), set as ``motion_init_w``
    where informative; ``(cfg, None)`` with a warning where the sweep cannot give an estimate
    (too few aorta masks, no breathing), and ``w`` then starts at 0."""
    from inrjax.breathing.along_vessel import estimate_along_vessel

    try:
        est = estimate_along_vessel(sweep.frames, sweep.labels, sweep.W_T_I, breath_mm, train_mask)
    except ValueError as e:  # an aid to the fit, not a requirement (e.g. a PLUS sweep without labels)
        log.warning("breathing shift from the images not estimated (%s): w starts at 0", e)
        est = None
    else:
        log.info("breathing shift from the images: c = %+.2f mm/mm along %s, ap = %.2f, gain %.3f (%s)", est.c,
                 np.round(est.axis, 2).tolist(), est.ap, est.gain,
                 "used" if est.informative else "not informative: w starts at 0")
    b = cfg.breathing
    if est is not None and b.motion_hold_along_vessel:
        b = dataclasses.replace(b, motion_hold_axis=[float(x) for x in est.axis])
    if est is not None and est.informative:
        b = dataclasses.replace(b, motion_init_w=[float(x) for x in est.w])
        if b.motion_hold_estimate:
            b = dataclasses.replace(b, motion_w_lr_scale=0.0)
    else:  # no estimate to pull towards: w learns freely from 0
        b = dataclasses.replace(b, motion_w_prior=0.0)
    return (cfg if b == cfg.breathing else dataclasses.replace(cfg, breathing=b)), est


def breathing_state(cfg: Config, sweep: Sweep) -> np.ndarray | None:
    """``[N]`` breathing state (mm) of every frame for ``breathing=motion``, else ``None``.

    Raises:
      BreathingPhaseError: the sweep has no trajectory, or its AP trace has no exhale minimum.
    """
    if cfg.breathing.mode != "motion":
        return None
    from inrjax.breathing.phase import BreathingPhaseError, breathing_state_mm

    if sweep.trajectory is None:
        raise BreathingPhaseError("breathing=motion: the sweep has no probe-tip trajectory to take the "
                                  "breathing state from")
    return breathing_state_mm(sweep.trajectory, sweep.timestamps)[0]


def corrected_poses(W_T_I: np.ndarray, breath_mm: np.ndarray | None, params: dict) -> np.ndarray:
    """``[N, 4, 4]`` poses moved to the exhale reference by a fit's motion correction (as is without one)."""
    if breath_mm is None or not isinstance(params, dict) or "motion" not in params:
        return W_T_I
    m = jax.device_get(params["motion"])
    shift = np.asarray(motion_lib.shift_mm(m, breath_mm, np.arange(len(breath_mm))), np.float64)
    out = np.array(W_T_I, np.float64, copy=True)
    out[:, :3, 3] -= shift
    return out


def fingerprint(cfg: Config, sweep: Sweep) -> dict[str, Any]:
    """What a checkpoint must match to be resumed: model, schedule, seed and data identity
    (and, for ``breathing=motion``, the correction's settings: its params are in the state)."""
    h = hashlib.sha256()
    for a in (sweep.frames, sweep.labels, sweep.W_T_I):
        h.update(np.ascontiguousarray(a).tobytes())
    out = {"inr": dataclasses.asdict(cfg.inr), "train": dataclasses.asdict(cfg.train), "seed": cfg.seed,
           "seeds": cfg.seeds,
           "data": dataclasses.asdict(cfg.data), "data_sha256": h.hexdigest()}
    if cfg.breathing.mode == "motion":
        out["breathing"] = dataclasses.asdict(cfg.breathing)
    return out


def equivalent_radius_mm(fg_prob: np.ndarray, grid: Grid, axis: int = 1, level: float = 0.5,
                         trim: float = 0.15) -> np.ndarray:
    """Per slice along ``axis``, the radius of the circle with the area of ``prob > level``.

    The first and last ``trim`` fraction of slices are dropped (the sweep's ends).
    Returns ``[K]`` radii in mm.
    """
    from inrjax.mesh.boundary import area_radii

    r = area_radii(fg_prob, grid.spacing_mm, axis, level)
    k = len(r)
    lo, hi = int(trim * k), int((1 - trim) * k)
    return r[lo:hi]


def evaluate_holdout(fit_apply, state: FitState, sweep: Sweep, mask: np.ndarray,
                     breath_mm: np.ndarray | None = None) -> dict[str, float]:
    """Intensity PSNR (peak 1) and label Dice on the held-out frames' in-fan pixels.

    With a motion correction (``breath_mm``), each held-out frame is first moved to the exhale
    reference (its residual translation is the one the smoothness prior interpolated).
    """
    if not mask.any():
        return {}
    fan = calibration.fan_mask(sweep.geometry)
    W_T_I = corrected_poses(sweep.W_T_I, breath_mm, state.kept_params)
    pts = synthetic.frame_world_points(W_T_I[mask], *sweep.image_shape)[:, fan].reshape(-1, 3)
    p = (pts - np.asarray(state.center_mm)) / np.asarray(state.half_extent_mm)
    ip, logits = evaluate_points(fit_apply, state.kept_params, p)
    target = sweep.frames[mask][:, fan].reshape(-1)
    mse = float(np.mean((ip - target) ** 2))
    lab = sweep.labels[mask][:, fan].reshape(-1) > 0
    pred = logits.argmax(-1) > 0
    dice = 2 * float((pred & lab).sum()) / max(float(pred.sum() + lab.sum()), 1.0)
    return {"holdout_psnr_db": 10 * np.log10(1.0 / max(mse, 1e-12)), "holdout_dice": dice,
            "holdout_frames": int(mask.sum())}


def select_training_frames(cfg: Config, sweep: Sweep, held: np.ndarray) -> np.ndarray:
    """``[N]`` bool: valid, in the breathing phase, not held out, every ``stride``-th."""
    from inrjax.breathing.phase import phase_mask

    keep = phase_mask(sweep, cfg.breathing.mode, **(
        {"half_window_s": cfg.breathing.half_window_s} if cfg.breathing.mode == "exhale" else {}))
    keep &= ~held
    if cfg.breathing.stride > 1:
        idx = np.flatnonzero(keep)
        keep = np.zeros_like(keep)
        keep[idx[:: cfg.breathing.stride]] = True
    if not keep.any():
        raise ValueError(f"breathing={cfg.breathing.mode}: no frame left to train on")
    return keep


def quality_check(cfg: Config, sweep: Sweep, train_mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict]:
    """``(labels [N,H,W], semantic_weight [N], info)`` after the paper's segmentation QC."""
    if not sweep.labels.any():  # e.g. a PLUS sweep: intensity only, no label loss at all
        return sweep.labels, np.zeros(sweep.num_frames, np.float32), {"qc_flagged": 0, "labels": False}
    if not cfg.qc.enabled:
        return sweep.labels, np.ones(sweep.num_frames, np.float32), {"qc_flagged": 0}
    from inrjax.breathing.qc import segmentation_qc

    r = segmentation_qc(sweep.labels, calibration.pixel_spacing_mm(sweep.geometry),
                        max_rel_change=cfg.qc.max_rel_change, window=cfg.qc.window, slice_mask=train_mask,
                        reference=cfg.qc.reference, max_shift_rel=cfg.qc.max_shift_rel)
    return r.labels, r.weight, {"qc_flagged": int((r.flagged & train_mask).sum())}


def label_volume(prob_xyz: np.ndarray, grid: Grid):
    from inrjax.mesh.volume import LabelVolume

    return LabelVolume(prob=prob_xyz, origin_mm=np.asarray(grid.origin_mm), spacing_mm=np.asarray(grid.spacing_mm),
                       sweep_axis=1)


def extract_mesh(cfg: Config, prob_xyz: np.ndarray, grid: Grid, method: str | None = None) -> tuple[Mesh, dict]:
    """Surface of ``prob = level`` by ``mesh.method`` (``cubes`` or ``paper``)."""
    from inrjax.mesh.cubes import marching_cubes

    vol = label_volume(prob_xyz, grid)
    method = method or cfg.mesh.method
    if method == "cubes":
        return marching_cubes(vol, level=cfg.mesh.level)
    if method == "paper":
        from inrjax.mesh.poisson import reconstruct_paper  # pymeshlab: only where Poisson meshes are made

        return reconstruct_paper(vol, level=cfg.mesh.level, k=cfg.mesh.fps_k, spacing_mm=cfg.mesh.fps_spacing_mm,
                                 depth=cfg.mesh.poisson_depth)
    raise ValueError(f"mesh.method must be 'cubes' or 'paper', got {method!r}")


def truth_probability(truth: Truth, grid: Grid, covered: np.ndarray) -> np.ndarray | None:
    """The true aorta as a sub-voxel 'probability' (0.5 on the wall) inside the imaged region."""
    if truth.sdf is None:
        return None
    centres = grid.voxel_centres(np.arange(grid.num_voxels)).reshape(grid.shape + (3,))
    sd = truth.sdf(centres)
    prob = np.clip(0.5 - sd / (2.0 * min(grid.spacing_mm)), 0.0, 1.0)
    return np.where(covered, prob, 0.0).astype(np.float32)


def compounding_factors(grid_spacing_mm, pixel_mm: float) -> tuple[int, int, int]:
    """Per-axis integer factors ``k`` so that ``k * spacing >= pixel / 2``: the coarsest
    multiple of the sampling grid that is still no coarser than needed (1 where the grid is
    already at least half a pixel)."""
    return tuple(max(1, int(np.ceil(pixel_mm / (2.0 * s) - 1e-9))) for s in grid_spacing_mm)


def compounded_probability(cfg: Config, sweep: Sweep, labels: np.ndarray, train_mask: np.ndarray,
                           grid: Grid) -> np.ndarray:
    """Baseline: the training frames' aorta masks compounded into ``grid`` -> ``[X, Y, Z]`` in [0, 1].

    Each frame pastes its pixels into the nearest voxels, so on a grid much finer than the pixels
    most voxels stay empty and hole filling cannot close the gaps (V1, 1.35 mm pixels: fine at
    1 mm, volume -77 % at 0.5 mm). With ``baseline.coarsen_to_pixels`` the masks are compounded on
    the coarsest integer multiple of ``grid`` that is no coarser than half a pixel (what a PLUS
    user sets as output spacing) and the volume is interpolated trilinearly onto ``grid``.
    """
    from scipy import ndimage

    from inrjax.baselines import compounding as comp

    pixel = max(calibration.pixel_spacing_mm(sweep.geometry))
    factors = (compounding_factors(grid.spacing_mm, pixel) if cfg.baseline.coarsen_to_pixels else (1, 1, 1))
    spacing = tuple(float(s * k) for s, k in zip(grid.spacing_mm, factors))
    shape = tuple(int(np.ceil((n - 1) / k)) + 1 for n, k in zip(grid.shape, factors))
    finest = float(min(spacing))
    opts = comp.CompoundingOptions(
        output_spacing=spacing, interpolation=cfg.baseline.interpolation,
        compounding=cfg.baseline.compounding, fill_holes=cfg.baseline.fill_holes,
        hole_filling=(comp.HoleFillingElement.gaussian_mm(finest),) if cfg.baseline.fill_holes else (),
        fixed_point=False,
    )
    if pixel > 2.0 * finest:
        log.warning("compounding on a %.3g mm grid, under half the frames' %.3g mm pixels: expect holes "
                    "between frames and a fragmented baseline mesh (baseline.coarsen_to_pixels=true "
                    "avoids it)", finest, pixel)
    cgrid = comp.Grid(origin=tuple(grid.origin_mm), spacing=spacing, shape=shape)
    fan = calibration.fan_mask(sweep.geometry)
    masks = np.where(fan, (labels > 0).astype(np.float32), 0.0)
    res = comp.compound(masks, sweep.W_T_I, train_mask, opts, cgrid)
    volume = np.asarray(res.volume, np.float32).transpose(2, 1, 0)
    if factors == (1, 1, 1):
        return volume
    # Both grids share voxel (0, 0, 0); fine voxel i sits at coarse index i / k.
    coords = np.meshgrid(*(np.arange(n) / k for n, k in zip(grid.shape, factors)), indexing="ij")
    return ndimage.map_coordinates(volume, coords, order=1, mode="nearest").astype(np.float32)


def truth_max_diameter(truth_mesh: Mesh) -> tuple[float | None, bool]:
    """``(diameter, at_end)``: maximum diameter (mm) of the imaged truth's mesh, ``None``
    (logged) where it is not a tube, and whether it lies at an end of the imaged region
    (logged: the sweep stopped or started on the aneurysm, whose widest part was not imaged)."""
    from inrjax.metrics.diameter import max_diameter

    try:
        md = max_diameter(truth_mesh)
    except ValueError as e:
        log.warning("truth diameter: %s", e)
        return None, False
    if md["at_end"]:
        log.warning("truth diameter: the imaged maximum (%.1f mm) lies at an end of the imaged region; the "
                    "widest part of the aneurysm may lie outside the sweep, and every method's diameter there "
                    "depends on where its mesh is cut (start the sweep earlier or run it longer)",
                    md["max_diameter_mm"])
    return md["max_diameter_mm"], md["at_end"]


def score(cfg: Config, mesh: Mesh, truth_mesh: Mesh | None, truth_diameter_mm: float | None) -> dict[str, Any]:
    """Roughness (paper Table I) and, with a truth, ASSD/HD95/Dice/volume change/diameter error.

    ``truth_diameter_mm`` is the true maximum diameter *within the imaged region* (measured
    on ``truth_mesh`` the same way), so a sweep that stops short of the aneurysm is not
    scored against a diameter it never saw.
    """
    from inrjax.metrics.diameter import diameter_error
    from inrjax.metrics.roughness import roughness
    from inrjax.metrics.surface import accuracy

    out = dict(roughness(mesh, reference=truth_mesh, end_axis=1, end_margin_mm=cfg.metrics.roughness_end_margin_mm))
    if truth_mesh is not None:
        out.update(accuracy(mesh, truth_mesh, n_samples=cfg.metrics.n_samples,
                            dice_spacing_mm=cfg.metrics.dice_spacing_mm))
    if truth_diameter_mm is not None:
        try:
            out.update(diameter_error(mesh, truth_diameter_mm))
        except ValueError as e:
            out["diameter_error"] = str(e)
    return {k: v for k, v in out.items() if np.isscalar(v) or isinstance(v, str)}


def write_mesh(stem: Path, mesh: Mesh) -> None:
    """Write ``stem.ply`` and ``stem.stl`` atomically."""
    from inrjax.io.atomic import atomic_path

    tm = mesh.to_trimesh()
    for ext in ("ply", "stl"):
        with atomic_path(stem.with_suffix(f".{ext}")) as tmp:
            tm.export(tmp, file_type=ext)


def label_head_check(history: list[dict], labels: np.ndarray, train_mask: np.ndarray,
                     semantic_weight: np.ndarray, fan: np.ndarray, ratio: float = 0.5) -> dict[str, Any]:
    """Flag a fit whose label head never left the class prior (a diverged fit: no vessel anywhere).

    Binary case: the prior's cross-entropy is the entropy ``H(p)`` (nats) of the foreground
    fraction ``p`` of the training slices' in-fan pixels. A head that learned nothing but where
    in the fan the vessel may be stays near ``H(p)`` (seen: 0.096 against 0.116 nats with the
    6 x 256 SIREN at the paper's lr 1e-3 on a simulated sweep, no voxel above p = 0.5; lr 1e-4
    trains it to 0.004), a trained one ends far below (``fast`` preset: ~0.01). A final chunk
    cross-entropy above ``ratio * H(p)`` is flagged.
    """
    use = train_mask & (np.asarray(semantic_weight) > 0)
    if not history or "ce" not in history[-1] or not use.any():
        return {}
    p = float(np.mean(np.asarray(labels)[use][:, fan] > 0))
    prior = 0.0 if p in (0.0, 1.0) else -(p * np.log(p) + (1 - p) * np.log(1 - p))
    ce = float(history[-1]["ce"])
    collapsed = prior > 0 and ce > ratio * prior
    if collapsed:
        log.warning("the label head did not learn: final cross-entropy %.3f is the class prior's %.3f "
                    "(foreground %.1f %% of the pixels); the fit collapsed, try a lower train.lr (1e-4)",
                    ce, prior, 100 * p)
    return {"label_prior_ce": prior, "label_collapsed": bool(collapsed)}


def fit_seeds(cfg: Config, fit, data, store) -> tuple[list[FitState], list[dict[str, Any]]]:
    """Fit ``cfg.seeds`` INRs (seeds ``cfg.seed``, ``cfg.seed + 1``, ...), vmapped in one job.

    Returns one :class:`FitState` per seed and the (seed-mean) chunk history.
    """
    seeds = max(1, int(cfg.seeds))
    keys = [jax.random.fold_in(jax.random.PRNGKey(cfg.seed + s), 0) for s in range(seeds)]
    hyper = Hyper.from_config(train_config(cfg), motion_config(cfg))
    run = dict(checkpoints=store, progress=cfg.progress)
    if seeds == 1:
        state, history = run_fit(fit, data, keys[0], hyper, **run)
        return [state], history
    from inrjax.inr.data import stack_fit_data

    stacked = jax.tree.map(lambda x: jnp.stack([x] * seeds), hyper)
    state, history = run_fit(fit, stack_fit_data([data] * seeds), jnp.stack(keys), stacked, cohort=True, **run)
    return [jax.tree.map(lambda x, i=i: x[i], state) for i in range(seeds)], history


def motion_metrics(states: list[FitState], breath_mm: np.ndarray, train_mask: np.ndarray,
                   truth: Truth) -> dict[str, Any]:
    """``motion_w`` (seed mean) and residual stats of the learned correction, the breathing state's
    range, and the truth's ``motion_w_true`` / ``motion_w_error`` where known."""
    per_seed = [motion_lib.summary(jax.device_get(st.kept_params["motion"]), np.flatnonzero(train_mask)) for st in states]
    out: dict[str, Any] = {"motion_w": np.mean([m["motion_w"] for m in per_seed], 0).tolist()}
    if len(per_seed) > 1:
        out["motion_w_seeds"] = [m["motion_w"] for m in per_seed]
    for k in ("motion_delta_rms_mm", "motion_delta_max_mm"):
        if k in per_seed[0]:
            out[k] = float(np.mean([m[k] for m in per_seed]))
    out.update(breath_state_max_mm=float(np.max(breath_mm)), breath_state_min_mm=float(np.min(breath_mm)))
    if truth.motion_w is not None:
        out["motion_w_true"] = list(truth.motion_w)
        out["motion_w_error"] = float(np.linalg.norm(np.asarray(out["motion_w"]) - np.asarray(truth.motion_w)))
    return out


def seed_summary(per_seed: list[dict[str, Any]]) -> dict[str, Any]:
    """Mean of each numeric metric over the seeds that have it, with ``<key>_std`` beside it.

    Booleans are and-ed, other values come from the first seed that has them; with several
    seeds, ``seeds`` counts them and ``failed_seeds`` those without a mesh.
    """
    if len(per_seed) == 1:
        return dict(per_seed[0])
    out: dict[str, Any] = {}
    for k in dict.fromkeys(k for m in per_seed for k in m):
        vals = [m[k] for m in per_seed if k in m]
        if all(isinstance(x, bool) for x in vals):
            out[k] = all(vals)
        elif all(isinstance(x, (int, float)) for x in vals):
            out[k], out[f"{k}_std"] = float(np.mean(vals)), float(np.std(vals))
        else:
            out[k] = vals[0]
    out["seeds"] = len(per_seed)
    out["failed_seeds"] = sum("mesh_error" in m for m in per_seed)
    return out


def write_selection(path: Path, sweep: Sweep, train_mask: np.ndarray, held: np.ndarray,
                    semantic_weight: np.ndarray) -> None:
    """Which frames trained (for figures): timestamps, trajectory, masks, QC weights; atomic."""
    arrays = {"timestamps": sweep.timestamps, "train_mask": train_mask, "holdout_mask": held,
              "semantic_weight": semantic_weight}
    if sweep.trajectory is not None:
        arrays["trajectory"] = sweep.trajectory
    if sweep.force is not None:
        arrays["force"] = sweep.force
    write_npz(path, **arrays)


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


def run(cfg: Config, out_dir: str | Path) -> dict[str, Any]:
    """Run the main job and write its outputs into ``out_dir``; returns the metrics.

    Nothing is written until the inputs have loaded.

    Raises:
      RunRefusedError: ``out_dir`` holds a finished run, or ``resume_from`` holds no checkpoints.
      LabelCollapsedError: after writing every output, when the label head collapsed and
        ``allow_label_collapse`` is off.
    """
    out = Path(out_dir)
    check_output_dir(cfg, out)
    t_start = time.perf_counter()

    sweep, truth = load_data(cfg)
    if cfg.breathing.mode == "motion" and cfg.breathing.motion_w_from_truth:
        cfg = oracle_motion(cfg, truth)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "config.json", as_dict(cfg))
    write_json(out / "env.json", environment())
    if cfg.data.kind == "sim" and cfg.data.save_sweep:
        from inrjax.data.sweeps import save_sweep

        save_sweep(sweep, out / "sweep.npz")  # reusable with data=npz data.path=...
    held = holdout_mask(sweep.num_frames, cfg.data.holdout_every)
    train_mask = select_training_frames(cfg, sweep, held)
    labels, semantic_weight, qc_info = quality_check(cfg, sweep, train_mask)
    write_selection(out / "selection.npz", sweep, train_mask, held, semantic_weight)
    train_sweep = sweep.replace(labels=labels)
    breath = breathing_state(cfg, sweep)
    along = None
    if breath is not None and cfg.breathing.motion_along_vessel and cfg.breathing.motion_init_w is None:
        cfg, along = start_along_vessel(cfg, train_sweep, breath, train_mask)
        write_json(out / "config.json", as_dict(cfg))
    data = make_fit_data(train_sweep, train_mask=train_mask, semantic_weight=semantic_weight, breath_mm=breath)
    mcfg, tcfg = model_config(cfg, sweep.num_classes), train_config(cfg)
    # Paper batches: only the in-fan pixels of a slice carry loss, so evaluate just those
    # (same loss, ~2/3 of the work for a convex probe).
    fit = make_fit(mcfg, tcfg, sweep.num_frames, sweep.image_shape,
                   pixels_per_slice=int(data.num_pixels) if tcfg.batch == "slice" else None,
                   motion=motion_config(cfg))
    store = None
    if cfg.checkpoint:
        ckpt_dir = Path(cfg.resume_from) / "checkpoints" if cfg.resume_from else out / "checkpoints"
        store = CheckpointStore(ckpt_dir, fingerprint(cfg, sweep), every=tcfg.checkpoint_every)
    t0 = time.perf_counter()
    states, history = fit_seeds(cfg, fit, data, store)
    fit_s = time.perf_counter() - t0

    metrics: dict[str, Any] = {
        "frames": sweep.num_frames, "train_frames": int(train_mask.sum()), "fit_seconds": fit_s,
        "final_loss": history[-1]["loss"] if history else None,
        "samples_per_s": float(np.median([h["samples_per_s"] for h in history[1:]] or [0.0])), **qc_info,
    }
    if store is not None and store.restored_step:  # fit_seconds then leaves out the chunks before
        metrics.update(resumed_from=str(store.directory), resumed_after_chunk=store.restored_step)
    if tcfg.keep != "last":  # which epoch's (or step's) parameters the field is, seed 0's
        kept_step = int(states[0].kept_step)
        metrics.update(kept_loss=float(states[0].kept_loss),
                       **({"kept_epoch": kept_step // sweep.num_frames} if tcfg.batch == "slice"
                          else {"kept_step": kept_step}))
    fan = calibration.fan_mask(sweep.geometry)
    metrics.update(label_head_check(history, labels, train_mask, semantic_weight, fan))
    metrics.update(seed_summary([evaluate_holdout(fit.apply, st, sweep, held, breath) for st in states]))
    if breath is not None:
        metrics.update(motion_metrics(states, breath, train_mask, truth))
    if along is not None:
        metrics.update(motion_along_vessel_c=along.c, motion_along_vessel_ap=along.ap,
                       motion_along_vessel_gain=along.gain,
                       motion_along_vessel_used=along.informative,
                       motion_init_w=None if cfg.breathing.motion_init_w is None else list(cfg.breathing.motion_init_w))

    # The canonical (exhale) field is supported where the corrected frames lie (seed 0's correction);
    # compounding of the same frames uses the same corrected poses.
    ref_W_T_I = corrected_poses(sweep.W_T_I, breath, states[0].kept_params)
    lo, hi = bounding_box_mm(ref_W_T_I[train_mask], fan)
    grid = Grid.covering(lo, hi, cfg.sampling.spacing_mm)
    covered = coverage_mask(ref_W_T_I[train_mask], fan, grid)
    fgs = []
    for i, st in enumerate(states):
        intensity, probs = sample_field(fit.apply, st.kept_params, st.center_mm, st.half_extent_mm, grid,
                                        cfg.sampling.chunk, cfg.sampling.supersample)
        fgs.append(np.where(covered, 1.0 - probs[..., 0], 0.0).astype(np.float32))
        if i == 0:
            write_volumes(cfg, out, grid, intensity=np.where(covered, intensity, 0.0).astype(np.float32),
                          label_prob=fgs[0], coverage=covered)
    metrics["grid_shape"] = list(grid.shape)
    if truth.radius_mm is not None:
        r = equivalent_radius_mm(fgs[0], grid)
        metrics.update(radius_true_mm=truth.radius_mm, radius_mean_mm=float(r.mean()),
                       radius_error_mm=float(abs(r.mean() - truth.radius_mm)),
                       radius_max_abs_error_mm=float(np.abs(r - truth.radius_mm).max()))

    truth_mesh, truth_diameter = None, None
    truth_prob = truth_probability(truth, grid, covered)
    if truth_prob is not None:
        truth_mesh, _ = extract_mesh(cfg, truth_prob, grid, method="cubes")
        write_mesh(out / "truth_mesh", truth_mesh)
        truth_diameter, at_end = truth_max_diameter(truth_mesh)
        metrics.update(truth_max_diameter_imaged_mm=truth_diameter, truth_max_diameter_imaged_at_end=at_end,
                       truth_max_diameter_mm=truth.max_diameter_mm)
    compounded = None
    if cfg.baseline.enabled:
        compounded = compounded_probability(cfg, sweep.replace(W_T_I=ref_W_T_I), labels, train_mask, grid)
        write_volumes(cfg, out, grid, compounding_label_prob=compounded)
    if cfg.sampling.write_npz:
        write_fields(out / "fields.npz", grid, fgs, compounded, covered)
    metrics.update(score_methods(cfg, out, grid, fgs, compounded, truth_mesh, truth_diameter))
    from inrjax.io import figures

    if sweep.trajectory is not None:
        figures.trajectory_figure(out / "trajectory.png", sweep.timestamps, sweep.trajectory[:, 2], train_mask,
                                  sweep.force)
    sections = {"truth": truth_prob} if truth_prob is not None else {}
    sections["inr"] = fgs[0]
    if compounded is not None:
        sections["compounding"] = compounded
    figures.section_figure(out / "section.png", sections, grid.spacing_mm)
    metrics["total_seconds"] = time.perf_counter() - t_start
    write_json(out / "metrics.json", metrics)
    write_json(out / "history.json", history)
    if metrics.get("label_collapsed") and not cfg.allow_label_collapse:
        raise LabelCollapsedError(f"the label head collapsed to the class prior (label_collapsed in "
                                  f"{out / 'metrics.json'}): no vessel was learned; try a lower train.lr, or "
                                  "allow_label_collapse=true to accept it")
    return metrics


def score_methods(cfg: Config, out: Path, grid: Grid, inr_probs: list[np.ndarray], compounded: np.ndarray | None,
                  truth_mesh: Mesh | None, truth_diameter: float | None) -> dict[str, Any]:
    """Mesh and score every method: ``{"methods": {"inr": ..., "compounding": ...}, "inr_seeds": [...]}``.

    ``inr_probs`` holds one ``[X, Y, Z]`` label probability per seed (the INR row is their mean).
    With several seeds, ``inr_ensemble`` is the mesh of their mean probability (written as
    ``mesh_ensemble``): the seeds are fitted anyway, and averaging them removes the bumps and
    local widenings that differ from seed to seed; ``seed_agreement_dice`` (per seed) and
    ``seed_agreement_min`` say how well each seed agrees with their mean, with no truth needed.
    """
    inr_seeds = [mesh_and_score(cfg, out, "mesh" if i == 0 else None, fg, grid, truth_mesh, truth_diameter)
                 for i, fg in enumerate(inr_probs)]
    result: dict[str, Any] = {"methods": {"inr": seed_summary(inr_seeds)}}
    if len(inr_seeds) > 1:
        result["inr_seeds"] = inr_seeds
        mean_prob = np.mean(inr_probs, axis=0)
        agree = seed_agreement_dice(inr_probs, mean_prob=mean_prob)
        result.update(seed_agreement_dice=agree.tolist(), seed_agreement_min=float(agree.min()))
        for i in np.flatnonzero(agree < MIN_AGREEMENT_DICE):
            log.warning("seed %d disagrees with the others: Dice %.3f with the seeds' mean (under %.2f); "
                        "its mesh may have lost part of the vessel", i, agree[i], MIN_AGREEMENT_DICE)
        result["methods"]["inr_ensemble"] = mesh_and_score(cfg, out, "mesh_ensemble", mean_prob,
                                                           grid, truth_mesh, truth_diameter)
    if compounded is not None:
        result["methods"]["compounding"] = mesh_and_score(cfg, out, "mesh_compounding", compounded, grid, truth_mesh,
                                                          truth_diameter, method=cfg.baseline.mesh_method)
    return result


def write_fields(path: Path, grid: Grid, inr_probs: list[np.ndarray], compounded: np.ndarray | None,
                 covered: np.ndarray) -> None:
    """``fields.npz``: the grid, each seed's INR label probability, compounding's, the coverage."""
    arrays = {"origin_mm": np.asarray(grid.origin_mm), "spacing_mm": np.asarray(grid.spacing_mm),
              "inr": np.stack(inr_probs).astype(np.float32), "coverage": covered.astype(bool)}
    if compounded is not None:
        arrays["compounding"] = compounded.astype(np.float32)
    write_npz(path, **arrays)


def write_volumes(cfg: Config, out: Path, grid: Grid, **arrays: np.ndarray) -> None:
    """Write each ``name=[X, Y, Z]`` array as ``out/name.nii.gz`` / ``.mha`` (as ``cfg.sampling`` says)."""
    exts = [e for e, on in ((".nii.gz", cfg.sampling.write_nifti), (".mha", cfg.sampling.write_mha)) if on]
    for name, arr in arrays.items():
        for ext in exts:
            volumes.write_volume(out / f"{name}{ext}", arr, grid.origin_mm, grid.spacing_mm)


# Under this share of the surface in the kept component a mesh is reported split: specks of a
# trained field cost a few per cent; session 15's V2 compounding, cut by an empty voxel plane, kept 56 %.
SPLIT_WARN_FRACTION = 0.8


def mesh_and_score(cfg: Config, out: Path, stem: str | None, prob: np.ndarray, grid: Grid,
                   truth_mesh: Mesh | None, truth_diameter: float | None,
                   method: str | None = None) -> dict[str, Any]:
    """Mesh one method's probability volume, write it as ``out/stem.{ply,stl}`` (if ``stem``), score it."""
    method = method or cfg.mesh.method
    try:
        mesh, info = extract_mesh(cfg, prob, grid, method=method)
    except ValueError as e:  # a failed reconstruction should not take a whole multirun grid down
        log.warning("%s: %s", stem, e)
        return {"mesh_error": str(e)}
    if stem:
        write_mesh(out / stem, mesh)
    kept = info["kept_face_fraction"]  # every mesher ends in finish_mesh, which reports it
    if kept < SPLIT_WARN_FRACTION:
        log.warning("%s: the surface is split into %d pieces and the mesh keeps the largest, %.0f %% of it "
                    "(a gap between frames the volume did not bridge, or a lost vessel)",
                    stem or method, info["n_components"], 100 * kept)
    extra = {"hull_excess_mm": info["hull_excess_mm"]} if "hull_excess_mm" in info else {}
    return {"mesh_method": method, "watertight": bool(info.get("watertight", False)),
            "mesh_vertices": len(mesh.vertices), "mesh_kept_fraction": kept, **extra,
            **score(cfg, mesh, truth_mesh, truth_diameter)}


SUMMARY_KEYS = ("laplacian_mean_mm", "laplacian_median_mm", "volume_change", "assd_mm", "hd95_mm", "dice",
                "max_diameter_mm", "diameter_error_mm", "ellipse_diameter_error_mm", "watertight")


def summary_table(metrics: dict[str, Any]) -> str:
    """Aligned text: the run's scalars, then one column per method (INR, compounding)."""
    fmt = lambda v: f"{v:.4g}" if isinstance(v, float) else str(v)  # noqa: E731
    rows = [(k, v) for k, v in metrics.items() if isinstance(v, (int, float)) and not isinstance(v, bool)]
    width = max(len(k) for k, _ in rows)
    lines = [f"  {k:<{width}}  {fmt(v)}" for k, v in rows]
    methods = metrics.get("methods", {})
    if methods:
        names = list(methods)
        lines.append("")
        lines.append(f"  {'metric':<26}" + "".join(f"{n:>14}" for n in names))
        for k in SUMMARY_KEYS:
            if any(k in methods[n] for n in names):
                lines.append(f"  {k:<26}" + "".join(f"{fmt(methods[n].get(k, '-')):>14}" for n in names))
        for n in names:
            if "mesh_error" in methods[n]:
                lines.append(f"  {n}: {methods[n]['mesh_error']}")
    return "\n".join(lines)
