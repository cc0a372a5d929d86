"""Typed configuration: dataclass schemas registered in Hydra's ConfigStore.

This is the only module of the package that imports Hydra. YAML files under
``configs/`` fill these schemas; :func:`to_typed` turns a composed DictConfig
into plain frozen dataclasses that the rest of the code takes.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf

from inrjax import settings


@dataclass
class DataConfig:
    """Where the sweep comes from.

    kind: ``synthetic`` (analytic tube), ``npz`` (a saved Sweep), ``plus`` (PLUS sequence
    + config XML) or ``sim`` (the simulated robot + volunteer).
    holdout_every: every k-th training-eligible frame is held out for evaluation (0: none).
    save_sweep: ``sim``: also write the simulated sweep into the run directory (``sweep.npz``).
    """

    kind: str = "synthetic"
    path: Optional[str] = None
    plus_config: Optional[str] = None
    num_frames: int = 48
    width_px: int = 64
    height_px: int = 64
    length_mm: float = 96.0
    radius_mm: float = 10.0
    breathing_mm: float = 0.0
    breathing_period_s: float = 4.0
    breathing_w: List[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])  # tube motion per mm of skin
    frame_rate_hz: float = 10.0
    holdout_every: int = 4
    save_sweep: bool = True

    def __post_init__(self):
        settings.one_of("data.kind", self.kind, ("synthetic", "npz", "plus", "sim"))
        settings.integer_at_least("data.holdout_every", self.holdout_every, 0)
        for key in ("num_frames", "width_px", "height_px"):
            settings.integer_at_least(f"data.{key}", getattr(self, key), 2)
        for key in ("length_mm", "radius_mm", "breathing_period_s", "frame_rate_hz"):
            settings.positive(f"data.{key}", getattr(self, key))
        settings.at_least("data.breathing_mm", self.breathing_mm, 0.0)


@dataclass
class InrConfig:
    """Network shape (see :class:`inrjax.inr.siren.ModelConfig`)."""

    num_freqs: int = 10
    include_input: bool = True
    depth: int = 6
    width: int = 256
    omega0: float = 30.0
    hidden_omega0: float = 30.0
    dtype: str = "float32"  # or "bfloat16": hidden layers' matmuls and activations (GPU, bench/NOTES.md)

    def __post_init__(self):
        from inrjax.inr.siren import ModelConfig  # the network's own ranges (inr.depth >= 1, ...)

        ModelConfig(**dataclasses.asdict(self))


@dataclass
class TrainSchema:
    """Fit schedule (see :class:`inrjax.inr.train.TrainConfig`)."""

    name: str = "fast"
    batch: str = "pixels"
    batch_size: int = 2048
    epochs: int = 1000
    steps: int = 1000
    steps_per_chunk: int = 100
    lr: float = 1e-3
    lr_final_factor: float = 0.1
    semantic_lambda: float = 1.0
    checkpoint_every: int = 1
    slab_mm: float = 2.0  # the `fast` preset's (configs/train/fast.yaml); the paper's is 0
    grad_clip_norm: float = 0.0  # clip the gradient's global norm before Adam; 0: off
    adam_eps: float = 1e-8  # Adam's epsilon (optax's default)
    keep: str = "last"  # the parameters the fit returns: last | best (lowest-loss epoch) | ema
    ema_decay: float = 0.999  # keep=ema: the average's decay per step

    def __post_init__(self):
        from inrjax.inr.train import TrainConfig  # the schedule's own ranges (train.steps >= 1, ...)

        TrainConfig(**{k: v for k, v in dataclasses.asdict(self).items() if k != "name"})


@dataclass
class SamplingConfig:
    """Dense field sampling: voxel spacing (mm), chunk size (points per compiled call), and
    ``supersample``: average the field over ``s^3`` points per voxel instead of taking it at the
    centre (1: the centre; :func:`inrjax.sampling.grid.make_evaluator`)."""

    spacing_mm: float = 1.0
    chunk: int = 65536
    supersample: int = 1
    write_nifti: bool = True
    write_mha: bool = True
    write_npz: bool = True  # fields.npz: the label volumes + grid, to re-mesh without re-fitting

    def __post_init__(self):
        # Checked here, not at sampling time: a bad value would otherwise surface only after the fit.
        settings.positive("sampling.spacing_mm", self.spacing_mm)
        settings.integer_at_least("sampling.chunk", self.chunk, 1)
        settings.integer_at_least("sampling.supersample", self.supersample, 1)


@dataclass
class BreathingConfig:
    """Which frames train (paper Sec. II-B) and how breathing is compensated.

    mode: ``exhale`` (around local minima of the probe's AP trajectory), ``button``
    (breath-hold button pressed), ``none`` (every valid frame) or ``motion`` (every valid
    frame, each mapped to the exhale reference by the learned breathing correction of
    :mod:`inrjax.inr.motion`; its state per frame from the probe's AP trajectory).
    half_window_s: ``exhale``: keep frames within this time of each minimum.
    stride: keep every ``stride``-th selected frame (paper: 3 for breath-hold sweeps).
    motion_residual, motion_lr_scale, motion_l2, motion_smooth, motion_warmup,
    motion_register, motion_reference_mm, motion_init_w: ``motion`` only, see
    :class:`inrjax.inr.motion.MotionConfig`
    (per-frame residual translations on/off, the correction's lr relative to the field's, the
    residuals' magnitude and smoothness weights, the fraction of the schedule fitted on the
    reference frames alone, the fraction after it that registers the frames to the frozen
    field, the breathing state in mm up to which a frame is a reference frame, the starting
    ``w`` [3] in mm/mm, world frame).
    motion_w_from_truth: ``motion`` on simulated sweeps: fix ``w`` at the simulator's true
    motion (no residuals, not learned), the oracle that bounds what a learned ``w`` can reach.
    motion_along_vessel: ``motion`` without ``motion_init_w``: start ``w`` at the anatomy's
    shift along the sweep axis and along AP estimated from the images
    (:mod:`inrjax.breathing.along_vessel`), where that estimate is informative.
    motion_hold_along_vessel: with ``motion_along_vessel``, hold ``w``'s component along the
    sweep axis at that start (the estimate, or 0 where it is uninformative); the fit moves the rest.
    motion_hold_axis: the unit world axis that holds (set from the sweep by the above, or given).
    motion_w_lr_scale: ``w``'s learning rate relative to the residuals' (0: held at its start).
    motion_w_prior: weight of ``|w - motion_init_w|^2`` in the loss (a soft pull to the start).
    motion_hold_estimate: with ``motion_along_vessel``, hold all of ``w`` at the images' estimate
    where it is informative (``motion_w_lr_scale = 0``; the residuals still learn); where it is
    not, ``w`` learns from 0 as before.
    """

    mode: str = "none"
    half_window_s: float = 0.3
    stride: int = 1
    motion_residual: bool = True
    motion_lr_scale: float = 10.0
    motion_l2: float = 1e-3
    motion_smooth: float = 1e-1
    motion_warmup: float = 0.0
    motion_register: float = 0.0
    motion_reference_mm: float = 1.0
    motion_init_w: Optional[List[float]] = None
    motion_w_from_truth: bool = False
    motion_along_vessel: bool = False
    motion_hold_along_vessel: bool = False
    motion_hold_axis: Optional[List[float]] = None
    motion_w_lr_scale: float = 1.0
    motion_w_prior: float = 0.0
    motion_hold_estimate: bool = False

    def __post_init__(self):
        settings.one_of("breathing.mode", self.mode, ("exhale", "button", "none", "motion"))
        settings.positive("breathing.half_window_s", self.half_window_s)
        settings.integer_at_least("breathing.stride", self.stride, 1)


@dataclass
class QcConfig:
    """Segmentation quality check (paper Sec. II-C): largest component + radius against a
    reference: ``causal`` (the paper's moving average of previous good slices) or ``centred``
    (median of the neighbouring slices on both sides; follows aneurysm growth), which also
    flags an aorta centroid more than ``max_shift_rel`` reference radii from its neighbours'."""

    enabled: bool = True
    max_rel_change: float = 0.25
    window: int = 5
    reference: str = "centred"
    max_shift_rel: float = 0.5

    def __post_init__(self):
        settings.positive("qc.max_rel_change", self.max_rel_change)
        settings.integer_at_least("qc.window", self.window, 1)
        settings.one_of("qc.reference", self.reference, ("causal", "centred"))
        settings.positive("qc.max_shift_rel", self.max_shift_rel)


@dataclass
class MeshConfig:
    """Surface extraction: ``cubes`` (marching cubes of the label probability) or ``paper``
    (per-slice hull boundary, farthest-point sampling, normals, screened Poisson)."""

    method: str = "cubes"
    level: float = 0.5
    fps_k: int = 4000
    fps_spacing_mm: float | None = None  # set: one FPS point per this squared (mm^2), instead of fps_k
    poisson_depth: int = 8

    def __post_init__(self):
        # Checked here, not at meshing time: a bad value would otherwise surface only after the fit.
        settings.one_of("mesh.method", self.method, ("cubes", "paper"))
        settings.open_interval("mesh.level", self.level, 0.0, 1.0)
        if self.fps_spacing_mm is not None:
            settings.positive("mesh.fps_spacing_mm", self.fps_spacing_mm)
        settings.integer_at_least("mesh.fps_k", self.fps_k, 1)
        settings.integer_at_least("mesh.poisson_depth", self.poisson_depth, 1)


@dataclass
class BaselineConfig:
    """Conventional compounding of the same training frames' label masks ("no INR" column).

    mesh_method: how its volume is meshed (``cubes``, ``paper``); ``None``: as ``mesh.method``.
    coarsen_to_pixels: on a sampling grid finer than half the frames' pixels, compound on a
      coarser multiple of it and interpolate onto it (else the baseline breaks into pieces).
    """

    enabled: bool = True
    interpolation: str = "LINEAR"
    compounding: str = "MEAN"
    fill_holes: bool = True
    mesh_method: Optional[str] = None
    coarsen_to_pixels: bool = True

    def __post_init__(self):
        if self.mesh_method is not None:
            settings.one_of("baseline.mesh_method", self.mesh_method, ("cubes", "paper"))


@dataclass
class MetricsConfig:
    """Scoring against the ground truth: surface samples, Dice voxel size (mm)."""

    n_samples: int = 20000
    dice_spacing_mm: float = 1.0
    roughness_end_margin_mm: float = 2.0  # roughness of the wall: caps at the sweep's ends left out

    def __post_init__(self):
        settings.integer_at_least("metrics.n_samples", self.n_samples, 1)
        settings.positive("metrics.dice_spacing_mm", self.dice_spacing_mm)
        settings.at_least("metrics.roughness_end_margin_mm", self.roughness_end_margin_mm, 0.0)


@dataclass
class Config:
    """The whole run.

    resume_from: a previous run directory whose checkpoints this run continues.
    seeds: fits of different seeds (``seed``, ``seed + 1``, ...) vmapped in one job; the INR's
      metrics are their mean, with the spread and each seed's numbers beside it.
    cache_dir: simulated sweeps are kept here and reused by runs of the same volunteer and
      robot settings, and ``python -m inrjax`` keeps JAX's compilation cache in its ``jax/``
      (``null``: always simulate and compile; ``JAX_COMPILATION_CACHE_DIR`` overrides).
    overwrite: run in an output folder that already holds a finished run (its ``metrics.json``),
      replacing it; without it such a folder is refused before anything is written.
    allow_label_collapse: end with exit status 0 even when the label head collapsed to the
      class prior (``label_collapsed`` in ``metrics.json``); without it the run ends non-zero.
    """

    experiment: str = "default"
    seed: int = 0
    seeds: int = 1
    cache_dir: Optional[str] = None
    progress: bool = True
    checkpoint: bool = True
    resume_from: Optional[str] = None
    overwrite: bool = False
    allow_label_collapse: bool = False
    data: DataConfig = field(default_factory=DataConfig)
    inr: InrConfig = field(default_factory=InrConfig)
    train: TrainSchema = field(default_factory=TrainSchema)
    sampling: SamplingConfig = field(default_factory=SamplingConfig)
    mesh: MeshConfig = field(default_factory=MeshConfig)
    breathing: BreathingConfig = field(default_factory=BreathingConfig)
    qc: QcConfig = field(default_factory=QcConfig)
    baseline: BaselineConfig = field(default_factory=BaselineConfig)
    metrics: MetricsConfig = field(default_factory=MetricsConfig)
    # Simulator groups: free-form here, validated by sim/ (which owns their schema).
    volunteer: Optional[Dict[str, Any]] = None
    sim: Optional[Dict[str, Any]] = None

    def __post_init__(self):
        settings.integer_at_least("seeds", self.seeds, 1)
        settings.integer_at_least("seed", self.seed, 0)
        if self.resume_from is not None and not self.checkpoint:
            raise settings.SettingError(f"resume_from={self.resume_from!r} needs checkpoint=true (it resumes "
                                        "from that run's checkpoints)")


SUBCONFIGS = {"data": DataConfig, "inr": InrConfig, "train": TrainSchema, "sampling": SamplingConfig,
              "mesh": MeshConfig, "breathing": BreathingConfig, "qc": QcConfig, "baseline": BaselineConfig,
              "metrics": MetricsConfig}


# Groups whose YAML files fill a typed schema of this module (others belong to stages
# that validate their own keys).
TYPED_GROUPS = ("data", "inr", "train", "sampling", "mesh", "breathing", "qc", "baseline", "metrics",
                "debug", "experiment")


def register() -> None:
    """Register the schemas (idempotent)."""
    cs = ConfigStore.instance()
    cs.store(name="base_config", node=Config)
    for group, node in SUBCONFIGS.items():
        cs.store(group=group, name=f"base_{group}", node=node)


def to_typed(cfg: DictConfig | dict[str, Any]) -> Config:
    """A composed config as a :class:`Config` of plain dataclasses (unknown keys rejected)."""
    if isinstance(cfg, DictConfig):
        cfg = OmegaConf.to_container(cfg, resolve=True)
    cfg = {k: v for k, v in cfg.items() if k != "hydra"}
    kinds = {f.name: f.type for f in dataclasses.fields(Config)}
    sub = SUBCONFIGS
    out = {}
    for k, v in cfg.items():
        if k not in kinds:
            raise settings.SettingError(f"config: unknown key {k!r} (known: {', '.join(sorted(kinds))})")
        if k in sub:
            known = {f.name for f in dataclasses.fields(sub[k])}
            unknown = sorted(set(v) - known)
            if unknown:  # e.g. `+train.stpes=5`: a typo that would otherwise be a raw TypeError
                raise settings.SettingError(f"config: unknown key {k}.{unknown[0]} (known {k} keys: "
                                            f"{', '.join(sorted(known))})")
            out[k] = sub[k](**v)
        else:
            out[k] = v
    return Config(**out)


def as_dict(cfg: Config) -> dict[str, Any]:
    return dataclasses.asdict(cfg)
