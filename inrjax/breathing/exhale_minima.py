"""Exhale ends of a free-breathing sweep: the minima of the probe tip's AP height (paper Sec. II-B).

A probe resting on the abdomen rises with every inhalation; the exhale ends are
the local minima of its anteroposterior (AP) height. The robot also moves along a
curved abdomen, so the raw height carries a slow trend of several mm that can be
larger than the breathing itself; it is removed first by a robust low-order
polynomial fit in time (Tukey-bisquare IRLS), which the breathing cycles, being
zero-mean about their own median, barely bend. Minima are then found with
``scipy.signal.find_peaks`` on the negated residual, with a prominence and a
minimum period. The trend is then re-estimated through the exhale heights found
(at an exhale end the breathing offset is zero: a lower envelope) and the minima
re-detected; each is placed at the vertex of a 5-sample parabola so that noise
does not pick a neighbouring frame.
"""

from __future__ import annotations

import numpy as np
from scipy import interpolate, signal


class BreathingPhaseError(ValueError):
    """The breathing signal cannot give an exhale selection; the message says why."""


class NoExhaleMinimaError(BreathingPhaseError):
    """No exhale minimum was found in the AP-height trace."""


def ap_height_mm(trajectory_mm: np.ndarray, ap_direction: np.ndarray = (0.0, 0.0, 1.0)) -> np.ndarray:
    """Height ``[N]`` (mm) of the probe tip along the anterior direction.

    Args:
      trajectory_mm: ``[N, 3]`` probe-tip positions in world ``W``, mm.
      ap_direction: ``[3]`` anterior direction in ``W`` (world ``+z`` in the simulator).
    """
    traj = np.asarray(trajectory_mm, np.float64)
    if traj.ndim != 2 or traj.shape[1] != 3:
        raise BreathingPhaseError(f"trajectory: expected shape [N, 3], got {list(traj.shape)}")
    if not np.isfinite(traj).all():
        i = int(np.flatnonzero(~np.isfinite(traj).all(axis=1))[0])
        raise BreathingPhaseError(f"trajectory: frame {i} is NaN or inf")
    d = np.asarray(ap_direction, np.float64)
    n = np.linalg.norm(d)
    if d.shape != (3,) or not n > 0:
        raise BreathingPhaseError(f"ap_direction: expected a non-zero [3] vector, got {d.tolist()}")
    return traj @ (d / n)


def robust_trend(height_mm: np.ndarray, t_s: np.ndarray, degree: int = 3, iters: int = 10) -> np.ndarray:
    """Slow trend ``[N]`` of ``height_mm`` by a Tukey-bisquare IRLS polynomial fit in time.

    Args:
      height_mm: ``[N]`` AP height, mm.
      t_s: ``[N]`` timestamps, s.
      degree: polynomial degree (3 follows a curved abdomen over one sweep).
      iters: reweighting iterations.
    """
    h = np.asarray(height_mm, np.float64)
    t = np.asarray(t_s, np.float64)
    # Centre and scale time so the Vandermonde matrix is well conditioned.
    span = max(float(t[-1] - t[0]), 1e-9)  # 1e-9 s: guards a single-timestamp trace
    x = 2.0 * (t - t[0]) / span - 1.0
    V = np.vander(x, degree + 1)
    w = np.ones_like(h)
    trend = np.zeros_like(h)
    for _ in range(iters):
        coef, *_ = np.linalg.lstsq(V * w[:, None], h * w, rcond=None)
        trend = V @ coef
        r = h - trend
        # 4.685 * MAD/0.6745: the usual bisquare tuning (95% efficiency at the normal);
        # the 1e-12 mm floor keeps a noise-free trace from dividing by zero.
        s = 4.685 * max(np.median(np.abs(r - np.median(r))) / 0.6745, 1e-12)
        u = np.clip(r / s, -1.0, 1.0)
        w = 1.0 - u**2  # sqrt of the bisquare weight (1 - u^2)^2: rows are scaled by it
    return trend


def _smooth(x: np.ndarray, half: int) -> np.ndarray:
    """Centred moving average over ``2 half + 1`` samples, edges by reflection."""
    if half < 1:
        return x
    k = np.ones(2 * half + 1) / (2 * half + 1)
    return np.convolve(np.pad(x, half, mode="reflect"), k, mode="valid")


def _locate(res: np.ndarray, i: int, half: int, fit_half: int = 2) -> int:
    """Exhale index near ``i``: the lowest sample of ``res`` within ``half`` samples, moved to
    the rounded vertex of a least-squares parabola through the ``2 fit_half + 1`` samples around
    it (averages noise; wider fits are biased by the asymmetric breathing waveform)."""
    lo, hi = max(0, i - half), min(len(res), i + half + 1)
    j = lo + int(np.argmin(res[lo:hi]))
    lo, hi = max(0, j - fit_half), min(len(res), j + fit_half + 1)
    if hi - lo < 3:
        return j
    a, b, _ = np.polyfit(np.arange(lo, hi) - j, res[lo:hi], 2)
    if not a > 0:  # not convex here: keep the sample minimum
        return j
    return int(np.clip(round(j - b / (2.0 * a)), lo, hi - 1))


def exhale_envelope(h: np.ndarray, t: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Trend ``[N]`` through the heights at the minima ``idx``: at an exhale end the breathing
    offset is zero, so these points lie on the trend itself (lower envelope)."""
    if idx.size >= 4:
        return interpolate.CubicSpline(t[idx], h[idx], bc_type="natural")(t)
    if idx.size >= 2:
        return np.polyval(np.polyfit(t[idx], h[idx], 1), t)
    return np.full_like(h, h[idx[0]])


def exhale_minima(
    height_mm: np.ndarray,
    t_s: np.ndarray,
    *,
    min_period_s: float = 2.0,
    prominence_mm: float | None = None,
    min_prominence_mm: float = 0.5,
    prominence_fraction: float = 0.3,
    detrend_degree: int = 3,
    smooth_s: float = 0.0,
    refine_s: float = 0.3,
    envelope_iters: int = 2,
) -> np.ndarray:
    """Frame indices ``[K]`` (int, increasing) of the exhale ends: minima of the AP height.

    Args:
      height_mm: ``[N]`` AP height of the probe tip, mm.
      t_s: ``[N]`` strictly increasing timestamps, s.
      min_period_s: shortest breathing period accepted; minima closer than this are merged
        (``find_peaks`` ``distance``).
      prominence_mm: required prominence of a minimum; ``None``: ``prominence_fraction`` of
        the detrended trace's 5-95 percentile range, at least ``min_prominence_mm``.
      min_prominence_mm: floor of the automatic prominence, so a trace of pure noise has none.
      prominence_fraction: see ``prominence_mm``.
      detrend_degree: degree of the robust trend polynomial (:func:`robust_trend`).
      smooth_s: half-width of the moving average applied before detection, s (0: none);
        raise it for noisy (optically tracked) trajectories.
      refine_s: each minimum is placed at the lowest detrended sample within this time of
        the detected one, s.
      envelope_iters: re-detrending passes through the exhale heights found so far.
    Raises:
      NoExhaleMinimaError: if no minimum passes the prominence and period tests.
      BreathingPhaseError: on bad shapes, NaN, or non-increasing timestamps.
    """
    h = np.asarray(height_mm, np.float64)
    t = np.asarray(t_s, np.float64)
    if h.ndim != 1 or t.shape != h.shape:
        raise BreathingPhaseError(
            f"height/timestamps: expected two [N] arrays, got {list(h.shape)} and {list(t.shape)}"
        )
    if h.size < 3:
        raise BreathingPhaseError(f"height: need at least 3 frames to find a minimum, got {h.size}")
    if not (np.isfinite(h).all() and np.isfinite(t).all()):
        raise BreathingPhaseError("height/timestamps: contain NaN or inf")
    if (np.diff(t) <= 0).any():
        i = int(np.flatnonzero(np.diff(t) <= 0)[0]) + 1
        raise BreathingPhaseError(f"timestamps: frame {i} is not after frame {i - 1}")
    dt = float(np.median(np.diff(t)))
    smooth_half = int(round(smooth_s / dt))
    distance = max(1, int(np.floor(min_period_s / dt)))
    res = h - robust_trend(h, t, degree=detrend_degree)

    def detect(res: np.ndarray) -> tuple[np.ndarray, float, float]:
        sm = _smooth(res, smooth_half)
        lo, hi = np.percentile(sm, [5.0, 95.0])
        prom = prominence_mm if prominence_mm is not None else max(
            min_prominence_mm, prominence_fraction * (hi - lo))
        idx, _ = signal.find_peaks(-sm, prominence=prom, distance=distance)
        return idx, prom, hi - lo

    idx, prom, rng = detect(res)
    if idx.size == 0:
        raise NoExhaleMinimaError(
            f"trajectory AP height: no exhale minimum with prominence >= {prom:.3g} mm and period "
            f">= {min_period_s:.3g} s in {h.size} frames over {t[-1] - t[0]:.3g} s (detrended 5-95% "
            f"range {rng:.3g} mm); is the probe breathing with the patient? For a breath-hold "
            f"sweep use the button mask"
        )
    half = max(1, int(round(refine_s / dt)))
    sm_h = _smooth(h, smooth_half)
    for _ in range(envelope_iters):
        # Re-detrend through the exhale ends found so far (lower envelope), then re-detect.
        res = h - exhale_envelope(sm_h, t, idx)
        new, _, _ = detect(res)
        if new.size == 0:
            break
        idx = new
    out = np.unique([_locate(res, int(i), half) for i in idx])
    return out.astype(np.int64)
