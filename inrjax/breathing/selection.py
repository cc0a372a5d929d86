"""Which frames train (paper Sec. II-B): the breathing filter, the hold-out, the stride, QC.

:class:`BreathingConfig` is the ``breathing`` config group's schema; :class:`QcConfig` the
``qc`` group's. Both are consumed here.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from inrjax import settings
from inrjax.breathing.exhale_minima import BreathingPhaseError
from inrjax.breathing.phase import phase_mask
from inrjax.breathing.qc import segmentation_qc
from inrjax.breathing.state import breathing_state_mm
from inrjax.data import calibration
from inrjax.types import Sweep

MODES = ("exhale", "button", "none", "motion")


@dataclasses.dataclass(frozen=True)
class BreathingConfig:
    """Which frames train and how breathing is compensated.

    Attributes:
      mode: ``exhale`` (frames around the local minima of the probe's AP trajectory),
        ``button`` (breath-hold button pressed), ``none`` (every valid frame) or ``motion``
        (every valid frame, each mapped to the exhale reference by the learned breathing
        correction of :mod:`inrjax.inr.motion`, configured by the ``motion`` group).
      half_window_s: ``exhale``: keep frames within this time (s) of each minimum.
      stride: keep every ``stride``-th selected frame (paper: 3 for breath-hold sweeps).
    """

    mode: str = "none"
    half_window_s: float = 0.4
    stride: int = 1

    def __post_init__(self):
        settings.one_of("breathing.mode", self.mode, MODES)
        settings.positive("breathing.half_window_s", self.half_window_s)
        settings.integer_at_least("breathing.stride", self.stride, 1)


@dataclasses.dataclass(frozen=True)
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


def holdout_mask(n: int, every: int) -> np.ndarray:
    """``[n]`` bool, True for frames held out of training (every ``every``-th, not the ends)."""
    mask = np.zeros(n, bool)
    if every > 0:
        mask[every // 2 :: every] = True
        mask[[0, -1]] = False
    return mask


def select_training_frames(cfg: BreathingConfig, sweep: Sweep, held: np.ndarray) -> np.ndarray:
    """``[N]`` bool: valid, in the breathing phase, not held out, every ``stride``-th."""
    keep = phase_mask(sweep, cfg.mode, **({"half_window_s": cfg.half_window_s} if cfg.mode == "exhale" else {}))
    keep &= ~held
    if cfg.stride > 1:
        idx = np.flatnonzero(keep)
        keep = np.zeros_like(keep)
        keep[idx[:: cfg.stride]] = True
    if not keep.any():
        raise ValueError(f"breathing={cfg.mode}: no frame left to train on")
    return keep


def breathing_state(cfg: BreathingConfig, sweep: Sweep) -> np.ndarray | None:
    """``[N]`` breathing state (mm) of every frame for ``breathing=motion``, else ``None``.

    Raises:
      BreathingPhaseError: the sweep has no trajectory, or its AP trace has no exhale minimum.
    """
    if cfg.mode != "motion":
        return None
    if sweep.trajectory is None:
        raise BreathingPhaseError("breathing=motion: the sweep has no probe-tip trajectory to take the "
                                  "breathing state from")
    return breathing_state_mm(sweep.trajectory, sweep.timestamps)[0]


def quality_check(cfg: QcConfig, sweep: Sweep, train_mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict]:
    """``(labels [N,H,W], semantic_weight [N], info)`` after the paper's segmentation QC."""
    if not sweep.labels.any():  # e.g. a PLUS sweep: intensity only, no label loss at all
        return sweep.labels, np.zeros(sweep.num_frames, np.float32), {"qc_flagged": 0, "labels": False}
    if not cfg.enabled:
        return sweep.labels, np.ones(sweep.num_frames, np.float32), {"qc_flagged": 0}
    r = segmentation_qc(sweep.labels, calibration.pixel_spacing_mm(sweep.geometry),
                        max_rel_change=cfg.max_rel_change, window=cfg.window, slice_mask=train_mask,
                        reference=cfg.reference, max_shift_rel=cfg.max_shift_rel)
    return r.labels, r.weight, {"qc_flagged": int((r.flagged & train_mask).sum())}
