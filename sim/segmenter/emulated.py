"""Frame segmenter interface and an emulated segmenter that fails like real networks do.

``segment(label_true, image, key, cfg, motion_speed_mm_s) -> mask`` is the interface the
robot loop calls per frame; a learned segmenter can replace it with the same signature
(it may ignore ``label_true``). The emulation degrades the ground-truth label:

  - boundary jitter: the boundary moves by a smooth random field of ``jitter_px`` std;
  - under-/over-segmentation: the boundary moves in/out by ``under_px`` / ``over_px``;
  - false positives: a blob on the darkest round region away from the aorta (the IVC, the
    usual look-alike), following its dark pixels;
  - dropped frames: an empty mask.
Boundary moves act on an approximate signed distance: for a Gaussian-blurred mask
``m_s = blur(mask, s)`` a straight edge gives ``m_s = Phi(d / s)``, so
``d ~ s Phi^-1(m_s)`` (px, > 0 inside), exact for straight edges within about 2.5 s.
Event rates grow with motion: ``rate * (1 + speed / motion_ref_mm_s)``, clipped to 1.
With every rate and ``jitter_px`` zero the mask is exactly ``label_true``.
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np

Range = tuple[float, float]


@dataclasses.dataclass(frozen=True)
class SegmenterConfig:
    """Failure rates (per frame, at rest) and magnitudes (px). Hashable: a static arg.

    Attributes:
      drop_rate, under_rate, over_rate, fp_rate: event probabilities per frame (under and
        over are exclusive: ``under_rate + over_rate <= 1``).
      jitter_px: std of the smooth boundary displacement, px (0: off).
      jitter_scale_px: correlation length of that displacement, px.
      under_px, over_px: boundary shift ranges ``(lo, hi)``, px.
      fp_radius_px: false-positive blob radius, px (0: that of the true mask, at least 3).
      fp_dark_margin: FP blob covers pixels at most this much brighter than its darkest point.
      motion_ref_mm_s: speed at which every rate doubles, mm/s.
      sdf_scale_px: blur used for the approximate signed distance, px.
    """

    drop_rate: float = 0.0
    under_rate: float = 0.0
    over_rate: float = 0.0
    fp_rate: float = 0.0
    jitter_px: float = 0.0
    jitter_scale_px: float = 6.0
    under_px: Range = (1.5, 4.0)
    over_px: Range = (1.5, 4.0)
    fp_radius_px: float = 0.0
    fp_dark_margin: float = 0.15
    motion_ref_mm_s: float = 10.0
    sdf_scale_px: float = 4.0

    @classmethod
    def from_dict(cls, d: dict) -> "SegmenterConfig":
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})


def _gauss1d(sigma: float) -> np.ndarray:
    r = int(np.ceil(3 * sigma))
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma) ** 2)
    return (k / k.sum()).astype(np.float32)


@functools.lru_cache(maxsize=None)
def _blur_matrix(n: int, sigma_px: float) -> np.ndarray:
    """``[n, n]`` banded matrix of the zero-padded "same" convolution with :func:`_gauss1d`."""
    k = _gauss1d(sigma_px)
    r = len(k) // 2
    off = np.arange(n)[None, :] - np.arange(n)[:, None] + r  # A[i, j] = k[j - i + r]
    return np.where((off >= 0) & (off < len(k)), k[np.clip(off, 0, len(k) - 1)], 0.0).astype(np.float32)


def blur(x: jax.Array, sigma_px: float) -> jax.Array:
    """Separable Gaussian blur of ``[H, W]`` (zero padding), ``sigma_px`` static.

    Two banded matrix products instead of ``convolve2d``: the same sums, ~30x faster on
    XLA:CPU at 128 x 128 (``precision="highest"`` keeps them float32 on tensor cores).
    """
    h, w = x.shape
    x = jnp.dot(jnp.asarray(_blur_matrix(h, sigma_px)), x, precision="highest")
    return jnp.dot(x, jnp.asarray(_blur_matrix(w, sigma_px)).T, precision="highest")


def approx_sdf_px(mask: jax.Array, scale_px: float) -> jax.Array:
    """``[H, W]`` approximate signed distance to the mask boundary, px, > 0 inside."""
    soft = blur(mask.astype(jnp.float32), scale_px)
    # Clip away from 0 / 1 (1e-4): Phi^-1 is infinite there; |d| saturates near 3.7 scale.
    return scale_px * jax.scipy.special.ndtri(jnp.clip(soft, 1e-4, 1.0 - 1e-4))


def level_to_area(d: jax.Array, area_px: jax.Array) -> jax.Array:
    """``d [H, W]`` shifted so that exactly its ``area_px`` largest pixels are > 0.

    The blurred mask's 0.5 level lies inside a convex boundary (by about ``s^2 / 2R`` px: a
    20 % area loss for a 9 px radius at ``s = 4``); re-levelling keeps the unshifted mask at
    the true area, so under/over-segmentation and jitter move the boundary about the truth.
    """
    ranked = jnp.sort(d.ravel())[::-1]
    k = jnp.clip(area_px.astype(jnp.int32), 1, ranked.size - 1)
    return d - 0.5 * (ranked[k - 1] + ranked[k])


def _false_positive(mask, image, key, cfg: SegmenterConfig, d_true):
    """``[H, W]`` bool blob on the darkest round region away from the true mask."""
    H, W = image.shape
    img = image.astype(jnp.float32)
    smooth = blur(img, 2.0)  # 2 px: averages speckle over a small blob
    in_fan = blur((img > 0).astype(jnp.float32), 3.0) > 0.99  # 3 px inside the fan edge
    away = d_true < -3.0  # 3 px clear of the aorta
    noise = 1e-3 * jax.random.uniform(key, (H, W))  # breaks ties between equal pixels
    score = jnp.where(in_fan & away, smooth + noise, jnp.inf)
    idx = jnp.argmin(score)
    cy, cx = idx // W, idx % W
    area = mask.sum()
    radius = cfg.fp_radius_px if cfg.fp_radius_px > 0 else jnp.maximum(jnp.sqrt(area / jnp.pi), 3.0)
    yy, xx = jnp.mgrid[0:H, 0:W]
    disk = (yy - cy) ** 2 + (xx - cx) ** 2 <= radius**2
    dark = blur(img, 1.0) <= smooth[cy, cx] + cfg.fp_dark_margin
    return disk & dark & jnp.isfinite(score[cy, cx])


def segment_with_info(label_true, image, key, cfg: SegmenterConfig, motion_speed_mm_s=0.0):
    """:func:`segment` plus the events drawn: ``(mask, {"dropped", "under", "over", "fp"})``."""
    label_true = jnp.asarray(label_true)
    truth = label_true > 0
    scale = 1.0 + jnp.asarray(motion_speed_mm_s, jnp.float32) / cfg.motion_ref_mm_s
    rate = lambda r: jnp.clip(r * scale, 0.0, 1.0)  # noqa: E731
    k = jax.random.split(key, 7)
    dropped = jax.random.uniform(k[0]) < rate(cfg.drop_rate)
    u = jax.random.uniform(k[1])
    p_under, p_over = rate(cfg.under_rate), rate(cfg.over_rate)
    under = u < p_under
    over = (u >= p_under) & (u < p_under + p_over)
    fp = jax.random.uniform(k[2]) < rate(cfg.fp_rate)

    d = level_to_area(approx_sdf_px(truth, cfg.sdf_scale_px), truth.sum())
    shift = jnp.where(under, jax.random.uniform(k[3], (), jnp.float32, *cfg.under_px), 0.0)
    shift = shift - jnp.where(over, jax.random.uniform(k[4], (), jnp.float32, *cfg.over_px), 0.0)
    if cfg.jitter_px > 0:
        white = jax.random.normal(k[5], truth.shape)
        field = blur(white, cfg.jitter_scale_px)
        field = field / (jnp.std(field) + 1e-6)  # 1e-6: guards an all-constant field
        shift = shift + cfg.jitter_px * field
    moved = d - shift > 0
    moved = jnp.where(truth.any(), moved, False)
    changed = under | over | (cfg.jitter_px > 0)
    mask = jnp.where(changed, moved, truth)
    mask = mask | (fp & _false_positive(truth, image, k[6], cfg, d))
    mask = jnp.where(dropped, False, mask)
    return mask.astype(jnp.int32), {"dropped": dropped, "under": under, "over": over, "fp": fp}


def segment(label_true, image, key, cfg: SegmenterConfig, motion_speed_mm_s=0.0) -> jax.Array:
    """Emulated segmentation of one frame.

    Args:
      label_true: ``[H, W]`` int ground truth (> 0 = aorta).
      image: ``[H, W]`` float B-mode in [0, 1], 0 outside the fan (used for false positives).
      key: PRNG key (same key, same mask).
      cfg: static :class:`SegmenterConfig`.
      motion_speed_mm_s: ``[]`` anatomy speed relative to the probe, mm/s.
    Returns:
      ``[H, W]`` int32 mask, 1 = aorta.
    """
    return segment_with_info(label_true, image, key, cfg, motion_speed_mm_s)[0]
