"""Build a :class:`~inrjax.types.Cohort`: several sweeps padded to one frame count.

Padded frames are zeros with identity poses and ``frame_mask = False``; every consumer
(losses, sampling tables in :mod:`inrjax.inr.data`) takes the mask, so a padded volunteer
fits exactly as it would alone.
"""

from __future__ import annotations

import numpy as np

from inrjax.types import Cohort, Sweep, SweepError


def make_cohort(sweeps: list[Sweep], volunteer_ids: list[int] | None = None) -> Cohort:
    """Pad ``sweeps`` (same image shape) to the longest one.

    Args:
      sweeps: validated sweeps, one per volunteer.
      volunteer_ids: ``[V]`` ids used to derive per-volunteer keys (default ``0 .. V-1``).
    Raises:
      SweepError: no sweeps, or image shapes differ (naming the volunteer).
    """
    if not sweeps:
        raise SweepError("cohort: no sweeps given")
    shape = sweeps[0].image_shape
    for v, s in enumerate(sweeps):
        if s.image_shape != shape:
            raise SweepError(f"cohort: volunteer {v} has image shape {s.image_shape}, volunteer 0 has {shape}")
    n = max(s.num_frames for s in sweeps)
    V = len(sweeps)
    frames = np.zeros((V, n) + shape, np.float32)
    labels = np.zeros((V, n) + shape, np.int32)
    W_T_I = np.broadcast_to(np.eye(4), (V, n, 4, 4)).copy()
    mask = np.zeros((V, n), bool)
    for v, s in enumerate(sweeps):
        k = s.num_frames
        frames[v, :k], labels[v, :k], W_T_I[v, :k], mask[v, :k] = s.frames, s.labels, s.W_T_I, s.valid
    ids = np.arange(V) if volunteer_ids is None else np.asarray(volunteer_ids)
    if ids.shape != (V,):
        raise SweepError(f"cohort: volunteer_ids has shape {list(ids.shape)}, expected [{V}]")
    return Cohort(sweeps=list(sweeps), frames=frames, labels=labels, W_T_I=W_T_I, frame_mask=mask, volunteer_ids=ids)
