"""Scoring without ground truth, as images: the INR and compounding each predict the held-out frames, and
both are scored by PSNR and SSIM against them on the same pixels (those compounding covers).

Compounding predicts a held-out frame by reslicing, at its pose, the training frames compounded with
PLUS's LINEAR interpolation and MEAN (:mod:`inrjax.baselines.compounding.reslice`), on a grid of the
frames' pixel spacing, its holes filled by a Gaussian as wide as the training frames' median gap.
"""

from __future__ import annotations

import numpy as np
from skimage.metrics import structural_similarity

from inrjax.baselines.compounding.reslice import compound_intensity, reslice
from inrjax.data import calibration
from inrjax.types import Sweep


def psnr_ssim(pred: np.ndarray, target: np.ndarray, pixels: np.ndarray) -> tuple[float, float]:
    """PSNR (dB, peak 1) and mean SSIM (scikit-image, 7x7 window, data range 1) of ``pred [K, H, W]`` against
    ``target [K, H, W]`` over ``pixels [K, H, W]`` bool; outside them ``pred`` takes ``target``'s values, so the
    windows that reach past them compare only what lies inside."""
    if not pixels.any():
        return float("nan"), float("nan")
    pred = np.where(pixels, pred, target).astype(np.float64)
    target = np.asarray(target, np.float64)
    mse = float(np.mean((pred[pixels] - target[pixels]) ** 2))
    ssim = [structural_similarity(p, t, data_range=1.0, full=True)[1][m] for p, t, m in zip(pred, target, pixels)]
    return 10 * np.log10(1.0 / max(mse, 1e-12)), float(np.concatenate(ssim).mean())


def frame_gap_mm(W_T_I: np.ndarray, use: np.ndarray, mask: np.ndarray) -> float:
    """The median distance (mm) between the centres of consecutive frames of ``use``: the hole-filling
    width that bridges the gap a held-out frame leaves."""
    v, u = (np.mean(a) for a in np.nonzero(mask))
    centres = (W_T_I[use] @ np.array([u, v, 0.0, 1.0]))[:, :3]
    return float(np.median(np.linalg.norm(np.diff(centres, axis=0), axis=1))) if len(centres) > 1 else 0.0


def compounding_prediction(sweep: Sweep, train_mask: np.ndarray, held: np.ndarray,
                           W_T_I: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Compounding's held-out frames ``[K, H, W]`` from the training frames (poses ``W_T_I [N, 4, 4]``) and
    ``[K, H, W]`` bool: the pixels it covers (inside the data mask)."""
    mask = calibration.data_mask(sweep)
    spacing = max(calibration.pixel_spacing_mm(sweep.geometry))
    use = train_mask & sweep.valid
    comp = compound_intensity(sweep.replace(W_T_I=W_T_I), use, mask, spacing, frame_gap_mm(W_T_I, use, mask))
    values, covered = reslice(comp, W_T_I[held], mask)
    k = int(held.sum())
    pred = np.zeros((k, *mask.shape), np.float32)
    cover = np.zeros((k, *mask.shape), bool)
    pred[:, mask], cover[:, mask] = values, covered
    return pred, cover


def holdout_image_scores(sweep: Sweep, train_mask: np.ndarray, held: np.ndarray, W_T_I: np.ndarray,
                         inr_intensity: list[np.ndarray]) -> dict[str, dict[str, float]]:
    """``{"inr": {...}, "compounding": {...}}``: ``holdout_psnr_db``, ``holdout_ssim`` on the valid held-out
    frames' (``held [N]``) pixels compounding covers (the INR's: mean over the seeds, with ``_std``), and
    ``holdout_pixels``. ``inr_intensity``: each seed's prediction of the ``held`` frames' data pixels
    (:func:`inrjax.metrics.holdout.predict_held_out`, ``[K, P]``); ``W_T_I``: seed 0's corrected poses,
    which compounding uses."""
    use = held & sweep.valid
    if not use.any():
        return {}
    pred, cover = compounding_prediction(sweep, train_mask, use, W_T_I)
    target = sweep.frames[use]
    c_psnr, c_ssim = psnr_ssim(pred, target, cover)
    mask, valid = calibration.data_mask(sweep), sweep.valid[held]
    per_seed = []
    for intensity in inr_intensity:
        image = np.zeros(target.shape, np.float32)
        image[:, mask] = intensity[valid]
        per_seed.append(psnr_ssim(image, target, cover))
    psnr, ssim = np.array(per_seed).T
    inr = {"holdout_psnr_db": float(psnr.mean()), "holdout_ssim": float(ssim.mean())}
    if len(per_seed) > 1:
        inr.update(holdout_psnr_db_std=float(psnr.std()), holdout_ssim_std=float(ssim.std()))
    pixels = int(cover.sum())
    return {"inr": {**inr, "holdout_pixels": pixels},
            "compounding": {"holdout_psnr_db": c_psnr, "holdout_ssim": c_ssim, "holdout_pixels": pixels}}
