"""Scoring without ground truth: the fit against the frames it never trained on."""

from __future__ import annotations

import numpy as np

from inrjax.data import calibration, synthetic
from inrjax.mesh.boundary import area_radii
from inrjax.sampling.grid import evaluate_points
from inrjax.types import Sweep


def predict_held_out(fit_apply, state, sweep: Sweep, mask: np.ndarray,
                     W_T_I: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The fit's field at the held-out frames' (``mask [N]``, ``K`` of them) ``P`` data pixels
    (:func:`~inrjax.data.calibration.data_mask`): ``(intensity [K, P], logits [K, P, M])``.

    ``state`` is a :class:`~inrjax.inr.train.FitState`. ``W_T_I [N, 4, 4]``: the poses the fit's
    corrections imply (:meth:`inrjax.inr.motion_fit.MotionFit.corrected_poses`: a held-out frame's
    correction is the one the smoothness priors interpolated); default the sweep's.
    """
    fan = calibration.data_mask(sweep)
    W_T_I = sweep.W_T_I if W_T_I is None else W_T_I
    pts = synthetic.frame_world_points(W_T_I[mask], *sweep.image_shape)[:, fan].reshape(-1, 3)
    p = (pts - np.asarray(state.center_mm)) / np.asarray(state.half_extent_mm)
    ip, logits = evaluate_points(fit_apply, state.kept_params, p)
    k = int(mask.sum())
    return np.asarray(ip).reshape(k, -1), np.asarray(logits).reshape(k, -1, logits.shape[-1])


def holdout_scores(sweep: Sweep, mask: np.ndarray, intensity: np.ndarray, logits: np.ndarray) -> dict[str, float]:
    """Intensity PSNR (peak 1) and, where the sweep has masks, label Dice of :func:`predict_held_out`'s
    ``intensity [K, P]`` and ``logits [K, P, M]`` against the held-out frames (``mask [N]``)."""
    fan = calibration.data_mask(sweep)
    target = sweep.frames[mask][:, fan]
    mse = float(np.mean((intensity - target) ** 2))
    out = {"holdout_psnr_db": 10 * np.log10(1.0 / max(mse, 1e-12)), "holdout_frames": int(mask.sum())}
    if sweep.labels.any():  # a recording without masks has no Dice to score
        lab = sweep.labels[mask][:, fan] > 0
        pred = logits.argmax(-1) > 0
        out["holdout_dice"] = 2 * float((pred & lab).sum()) / max(float(pred.sum() + lab.sum()), 1.0)
    return out


def evaluate_holdout(fit_apply, state, sweep: Sweep, mask: np.ndarray,
                     W_T_I: np.ndarray | None = None) -> dict[str, float]:
    """Intensity PSNR (peak 1) and label Dice on the held-out frames' (``mask [N]``) in-fan pixels
    (:func:`predict_held_out`, then :func:`holdout_scores`); ``{}`` without held-out frames."""
    if not mask.any():
        return {}
    return holdout_scores(sweep, mask, *predict_held_out(fit_apply, state, sweep, mask, W_T_I))


def equivalent_radius_mm(fg_prob: np.ndarray, spacing_mm, axis: int = 1, level: float = 0.5,
                         trim: float = 0.15) -> np.ndarray:
    """``[K]`` per slice along ``axis``, the radius (mm) of the circle with the area of ``prob > level``;
    the first and last ``trim`` fraction of slices (the sweep's ends) are dropped."""
    r = area_radii(fg_prob, spacing_mm, axis, level)
    k = len(r)
    lo, hi = int(trim * k), int((1 - trim) * k)
    return r[lo:hi]
