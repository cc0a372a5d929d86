"""Where the breathing correction's ``w`` starts: zero, a given prior, the simulator's truth
(the oracle), or the images' estimate along the vessel and AP.

The run's config is never rewritten: :func:`starting_motion` returns the :class:`MotionConfig`
the fit uses, and what was estimated, for ``metrics.json``.
"""

from __future__ import annotations

import dataclasses
import logging
from typing import Any

import numpy as np

from inrjax.breathing.along_vessel import estimate_along_vessel
from inrjax.inr.motion import MotionConfig
from inrjax.types import Sweep

log = logging.getLogger(__name__)


def oracle(cfg: MotionConfig, truth_w) -> MotionConfig:
    """``cfg`` with ``w`` fixed at the simulator's truth ``truth_w [3]``: residuals off, lr 0."""
    if truth_w is None:
        raise ValueError("motion.w_from_truth: this sweep has no true motion (simulated sweeps only)")
    return dataclasses.replace(cfg, init_w=tuple(float(x) for x in truth_w), lr_scale=0.0, residual=False,
                               warmup=0.0, register=0.0)


def from_images(cfg: MotionConfig, sweep: Sweep, breath_mm: np.ndarray,
                train_mask: np.ndarray) -> tuple[MotionConfig, dict[str, Any]]:
    """``w``'s start along the sweep axis and AP estimated from the images
    (:mod:`inrjax.breathing.along_vessel`), used where informative; where the sweep cannot give
    an estimate (too few aorta masks, no breathing) ``w`` starts at 0 (warned)."""
    try:
        est = estimate_along_vessel(sweep.frames, sweep.labels, sweep.W_T_I, breath_mm, train_mask)
    except ValueError as e:  # an aid to the fit, not a requirement (e.g. a PLUS sweep without labels)
        log.warning("breathing shift from the images not estimated (%s): w starts at 0", e)
        return dataclasses.replace(cfg, w_prior=0.0), {}
    log.info("breathing shift from the images: c = %+.2f mm/mm along %s, ap = %.2f, gain %.3f (%s)", est.c,
             np.round(est.axis, 2).tolist(), est.ap, est.gain,
             "used" if est.informative else "not informative: w starts at 0")
    if cfg.hold_along_vessel:
        cfg = dataclasses.replace(cfg, hold_axis=tuple(float(x) for x in est.axis))
    if est.informative:
        cfg = dataclasses.replace(cfg, init_w=tuple(float(x) for x in est.w))
        if cfg.hold_estimate:
            cfg = dataclasses.replace(cfg, w_lr_scale=0.0)
    else:  # no estimate to pull towards: w learns freely from 0
        cfg = dataclasses.replace(cfg, w_prior=0.0)
    return cfg, {"motion_along_vessel_c": est.c, "motion_along_vessel_ap": est.ap,
                 "motion_along_vessel_gain": est.gain, "motion_along_vessel_used": est.informative,
                 "motion_init_w": None if cfg.init_w is None else list(cfg.init_w)}


def starting_motion(cfg: MotionConfig, sweep: Sweep, breath_mm: np.ndarray, train_mask: np.ndarray,
                    truth_w=None) -> tuple[MotionConfig, dict[str, Any]]:
    """``(the MotionConfig the fit uses, what was estimated for metrics.json)``. The non-rigid
    oracle (``field_from_truth``) learns nothing: its map is the truth's (``MotionFit``)."""
    if cfg.field_from_truth:
        return dataclasses.replace(cfg, lr_scale=0.0, residual=False, nonrigid=False, warmup=0.0, register=0.0,
                                   along_vessel=False, w_from_truth=False, w_prior=0.0), {}
    if cfg.w_from_truth:
        return oracle(cfg, truth_w), {}
    if cfg.along_vessel and cfg.init_w is None:
        return from_images(cfg, sweep, breath_mm, train_mask)
    return cfg, {}
