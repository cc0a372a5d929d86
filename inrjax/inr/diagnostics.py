"""What a finished fit says about itself: a collapsed label head, the learned breathing motion."""

from __future__ import annotations

import logging
from typing import Any

import jax
import numpy as np

from inrjax.inr import deformation, pose_refine
from inrjax.inr import motion as motion_lib

log = logging.getLogger(__name__)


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


def motion_metrics(states: list, breath_mm: np.ndarray, train_mask: np.ndarray, truth_w=None) -> dict[str, Any]:
    """``motion_w`` (seed mean) and residual stats of the learned correction of ``states``
    (:class:`~inrjax.inr.train.FitState` per seed), the breathing state's range, and the truth's
    ``motion_w_true`` / ``motion_w_error`` where ``truth_w [3]`` is known."""
    per_seed = [motion_lib.summary(jax.device_get(st.kept_params["motion"]), np.flatnonzero(train_mask))
                for st in states]
    out: dict[str, Any] = {"motion_w": np.mean([m["motion_w"] for m in per_seed], 0).tolist()}
    if len(per_seed) > 1:
        out["motion_w_seeds"] = [m["motion_w"] for m in per_seed]
    for k in ("motion_delta_rms_mm", "motion_delta_max_mm"):
        if k in per_seed[0]:
            out[k] = float(np.mean([m[k] for m in per_seed]))
    out.update(breath_state_max_mm=float(np.max(breath_mm)), breath_state_min_mm=float(np.min(breath_mm)))
    if truth_w is not None:
        out["motion_w_true"] = list(truth_w)
        out["motion_w_error"] = float(np.linalg.norm(np.asarray(out["motion_w"]) - np.asarray(truth_w)))
    return out


def correction_metrics(fit, states: list, data, train_mask: np.ndarray) -> dict[str, Any]:
    """What the per-frame corrections of ``fit`` (:class:`~inrjax.inr.train.Fit`) learned, over the
    training frames, for each seed's state in ``states`` (means over seeds): the pose corrections'
    RMS; the non-rigid breathing field's smallest Jacobian determinant (at the largest breathing
    state and rate, the worst seed's)."""
    c, frames, out = fit.corrections, np.flatnonzero(train_mask), {}
    params = [jax.device_get(st.kept_params) for st in states]
    if c.pose is not None:
        per = [pose_refine.summary(p["pose"]["xi"], frames, c.pose.radius_mm) for p in params]
        out.update({k: float(np.mean([m[k] for m in per])) for k in per[0]})
    if c.cfg is not None and "A" in params[0].get("motion", {}):
        s_max = float(np.max(np.asarray(data.breath_mm)))
        r_max = float(np.max(np.abs(np.asarray(data.breath_rate_mm_s))))
        dets = [deformation.min_jacobian_det({k: p["motion"][k] for k in ("A", "B") if k in p["motion"]},
                                             s_max, r_max, c.cfg.field_bound, np.asarray(data.half_extent_mm))
                for p in params]
        out["motion_field_min_jacobian_det"] = float(np.min(dets))
    return out
