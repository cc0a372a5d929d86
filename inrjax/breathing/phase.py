"""Which frames of a sweep are at exhale (paper Sec. II-B): the breathing-phase frame masks.

Free-breathing sweeps keep the frames near each exhale end found in the probe-tip trajectory
(:mod:`inrjax.breathing.exhale_minima`). Breath-hold sweeps carry a ``button`` mask instead
(pressed = holding at exhale); :func:`button_mask` uses it directly.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from inrjax.breathing.exhale_minima import BreathingPhaseError, ap_height_mm, exhale_minima

PhaseMode = Literal["exhale", "button", "none", "motion"]


def window_mask(t_s: np.ndarray, minima: np.ndarray, half_window_s: float) -> np.ndarray:
    """``[N]`` bool: frames within ``half_window_s`` (s) of any minimum's timestamp."""
    t = np.asarray(t_s, np.float64)
    tm = t[np.asarray(minima, np.int64)]
    # Half a microsecond of slack: frames exactly on the window edge stay in despite round-off.
    return (np.abs(t[:, None] - tm[None, :]) <= half_window_s + 5e-7).any(axis=1)


def exhale_mask(
    trajectory_mm: np.ndarray,
    t_s: np.ndarray,
    *,
    half_window_s: float = 0.3,
    ap_direction: np.ndarray = (0.0, 0.0, 1.0),
    **minima_kwargs,
) -> tuple[np.ndarray, np.ndarray]:
    """Exhale-phase frames of a free-breathing sweep (paper Sec. II-B).

    Args:
      trajectory_mm: ``[N, 3]`` probe-tip positions in ``W``, mm.
      t_s: ``[N]`` timestamps, s.
      half_window_s: keep frames within this time of each exhale minimum, s.
      ap_direction: ``[3]`` anterior direction in ``W``.
      **minima_kwargs: passed to :func:`exhale_minima`.
    Returns:
      ``(mask [N] bool, minima [K] int)``.
    Raises:
      NoExhaleMinimaError: no minimum found.
    """
    h = ap_height_mm(trajectory_mm, ap_direction)
    minima = exhale_minima(h, t_s, **minima_kwargs)
    return window_mask(t_s, minima, half_window_s), minima


def button_mask(button: np.ndarray | None) -> np.ndarray:
    """``[N]`` bool breath-hold mask from the button signal (pressed = trusted frame).

    Raises:
      BreathingPhaseError: if the sweep has no button signal or it is never pressed.
    """
    if button is None:
        raise BreathingPhaseError("button: the sweep has no button signal; use breathing mode 'exhale'")
    b = np.asarray(button)
    if b.ndim != 1:
        raise BreathingPhaseError(f"button: expected shape [N], got {list(b.shape)}")
    b = b.astype(bool)
    if not b.any():
        raise BreathingPhaseError(f"button: never pressed in {b.size} frames, no breath-hold frame to keep")
    return b


def phase_mask(sweep, mode: PhaseMode = "exhale", **kwargs) -> np.ndarray:
    """``[N]`` bool frames of ``sweep`` (a :class:`~inrjax.types.Sweep`) to keep, AND ``sweep.valid``.

    Args:
      mode: ``"exhale"`` (trajectory minima, :func:`exhale_mask`), ``"button"``
        (:func:`button_mask`), ``"none"`` or ``"motion"`` (all valid frames; ``motion`` corrects
        them with :func:`inrjax.breathing.state.breathing_state_mm` instead of discarding them).
      **kwargs: passed to :func:`exhale_mask` in ``"exhale"`` mode.
    """
    valid = np.asarray(sweep.valid, bool)
    if mode in ("none", "motion"):  # motion: every frame trains, the motion model compensates
        return valid.copy()
    if mode == "button":
        return button_mask(sweep.button) & valid
    if mode == "exhale":
        if sweep.trajectory is None:
            raise BreathingPhaseError("trajectory: the sweep has no probe-tip trajectory; cannot find exhale")
        mask, _ = exhale_mask(sweep.trajectory, sweep.timestamps, **kwargs)
        return mask & valid
    raise BreathingPhaseError(f"mode must be 'exhale', 'button', 'none' or 'motion', got {mode!r}")
