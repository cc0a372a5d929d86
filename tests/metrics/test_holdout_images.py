"""Held-out frames as images: PSNR / SSIM on chosen pixels, and compounding resliced at a held-out pose."""

from __future__ import annotations

import numpy as np

from inrjax.data import calibration, synthetic
from inrjax.metrics.holdout_images import compounding_prediction, psnr_ssim


def test_psnr_and_ssim_on_the_chosen_pixels_only():
    rng = np.random.default_rng(0)
    target = rng.uniform(0.2, 0.8, (2, 40, 40))
    pixels = np.zeros(target.shape, bool)
    pixels[:, 5:30, 5:35] = True
    psnr, ssim = psnr_ssim(target, target, pixels)
    assert ssim == 1.0 and psnr >= 100
    off = np.where(pixels, target + 0.1, 0.0)  # 0.1 off on the pixels; garbage (0) elsewhere is not scored
    psnr, ssim = psnr_ssim(off, target, pixels)
    assert abs(psnr - 20.0) < 1e-9 and ssim < 1.0
    assert np.isnan(psnr_ssim(off, target, np.zeros_like(pixels))[0])


def test_compounding_reslices_a_uniform_fan_exactly_and_covers_only_between_frames():
    """Every in-fan pixel is 0.6 and the fan's outside 0: a held-out frame between training frames must read
    0.6 exactly wherever covered (outside pixels carry no weight, else the fan's edge would read less)."""
    geom = synthetic.default_geometry(32, 32)
    sweep, _ = synthetic.tube_sweep(num_frames=24, length_mm=23.0, geometry=geom)
    fan = calibration.fan_mask(geom)
    sweep = sweep.replace(frames=np.where(fan, 0.6, 0.0).astype(np.float32)[None].repeat(24, 0))
    held = np.zeros(24, bool)
    held[[5, 12]] = True
    pred, cover = compounding_prediction(sweep, ~held, held, sweep.W_T_I)
    assert cover[:, fan].mean() > 0.9 and not cover[:, ~fan].any()
    np.testing.assert_allclose(pred[cover], 0.6, atol=1e-5)
    far = sweep.W_T_I.copy()
    far[held, 1, 3] += 500.0  # held-out frames half a metre away: nothing to reslice
    assert not compounding_prediction(sweep, ~held, held, far)[1].any()
