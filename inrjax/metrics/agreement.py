"""Agreement between a job's fit seeds: a check that needs no ground truth (real sweeps).

A fit can fail in a way the training loss does not show: between the exhale clusters the kept
frames leave gaps of several mm along the vessel where a field trained on planes is
unconstrained, and one seed in three of the `fast` preset on planes let the label collapse
there (V2, perfect masks: that seed's Dice with the seeds' mean 0.93, the others' 0.98-0.99).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

# Below this Dice with the seeds' mean a seed is reported as disagreeing (module docstring).
MIN_AGREEMENT_DICE = 0.95


def seed_agreement_dice(probs: Sequence[np.ndarray], level: float = 0.5,
                        mean_prob: np.ndarray | None = None) -> np.ndarray:
    """``[S]`` Dice of each seed's ``prob > level`` with the seeds' mean probability's.

    Args:
      probs: ``S >= 2`` label probabilities of the same grid, each ``[X, Y, Z]`` in [0, 1].
      mean_prob: their mean ``[X, Y, Z]``, where the caller has it already (the ensemble mesh).
    """
    if len(probs) < 2:
        raise ValueError(f"seed_agreement_dice: needs at least 2 seeds, got {len(probs)}")
    mean = (np.mean(probs, axis=0) if mean_prob is None else mean_prob) > level
    mean_count = mean.sum()
    out = []
    for p in probs:
        b = p > level
        denom = b.sum() + mean_count
        out.append(2.0 * (b & mean).sum() / denom if denom else 1.0)
    return np.asarray(out, np.float64)
