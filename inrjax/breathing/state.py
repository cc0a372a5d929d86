"""The breathing state of every frame: the skin's displacement from exhale, for the motion model.

Instead of discarding the frames away from exhale (:mod:`inrjax.breathing.phase`), the motion
model (:mod:`inrjax.inr.motion`) keeps them all and moves each back by its breathing state.
"""

from __future__ import annotations

import numpy as np

from inrjax.breathing.exhale_minima import NoExhaleMinimaError, ap_height_mm, exhale_envelope, exhale_minima


def _held_envelope(h: np.ndarray, t: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """:func:`~inrjax.breathing.exhale_minima.exhale_envelope`, but continued linearly (end slope) before the first and after the last
    minimum, where a cubic spline's end polynomial would drift away from the trend."""
    env = exhale_envelope(h, t, idx)
    if idx.size < 2:
        return env
    lo, hi = int(idx[0]), int(idx[-1])
    for edge, inner, mask in ((lo, lo + 1, t < t[lo]), (hi, hi - 1, t > t[hi])):
        slope = (env[inner] - env[edge]) / (t[inner] - t[edge])
        env[mask] = env[edge] + slope * (t[mask] - t[edge])
    return env


def breathing_state_mm(
    trajectory_mm: np.ndarray,
    t_s: np.ndarray,
    *,
    ap_direction: np.ndarray = (0.0, 0.0, 1.0),
    **minima_kwargs,
) -> tuple[np.ndarray, np.ndarray]:
    """Breathing state ``s [N]`` (mm, 0 at exhale) of every frame of a free-breathing sweep.

    The probe rides the skin, so its AP height minus the lower envelope through the exhale
    minima (the trend of a curved abdomen removed) estimates the skin's displacement d(t)
    from exhale. The motion model (:mod:`inrjax.inr.motion`) maps a frame observed at
    state ``s`` back to the exhale reference by ``p - s w - delta``.

    Args:
      trajectory_mm: ``[N, 3]`` probe-tip positions in ``W``, mm.
      t_s: ``[N]`` timestamps, s.
      ap_direction: ``[3]`` anterior direction in ``W``.
      **minima_kwargs: passed to :func:`exhale_minima`.
    Returns:
      ``(s [N] mm, minima [K] int)``.
    Raises:
      NoExhaleMinimaError: the trace has no exhale minimum (no reference to measure from).
    """
    h = ap_height_mm(trajectory_mm, ap_direction)
    t = np.asarray(t_s, np.float64)
    try:
        minima = exhale_minima(h, t, **minima_kwargs)
    except NoExhaleMinimaError as e:
        raise NoExhaleMinimaError(f"breathing state for the motion model: {e}") from None
    return h - _held_envelope(h, t, minima), minima
