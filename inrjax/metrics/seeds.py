"""Several fit seeds' metrics as one row: their mean, with the spread beside it."""

from __future__ import annotations

from typing import Any

import numpy as np


def seed_summary(per_seed: list[dict[str, Any]]) -> dict[str, Any]:
    """Mean of each numeric metric over the seeds that have it, with ``<key>_std`` beside it.

    Booleans are and-ed, other values come from the first seed that has them; with several
    seeds, ``seeds`` counts them and ``failed_seeds`` those without a mesh.
    """
    if len(per_seed) == 1:
        return dict(per_seed[0])
    out: dict[str, Any] = {}
    for k in dict.fromkeys(k for m in per_seed for k in m):
        vals = [m[k] for m in per_seed if k in m]
        if all(isinstance(x, bool) for x in vals):
            out[k] = all(vals)
        elif all(isinstance(x, (int, float)) for x in vals):
            out[k], out[f"{k}_std"] = float(np.mean(vals)), float(np.std(vals))
        else:
            out[k] = vals[0]
    out["seeds"] = len(per_seed)
    out["failed_seeds"] = sum("mesh_error" in m for m in per_seed)
    return out
