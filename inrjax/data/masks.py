"""Binary-mask helpers shared by the pipeline and the simulator (host side, numpy / scipy)."""

from __future__ import annotations

import numpy as np
from scipy import ndimage


def largest_component(mask: np.ndarray, connectivity: int | None = None) -> np.ndarray:
    """Bool, the shape of ``mask``: its largest connected component (empty stays empty).

    Components are labelled within the mask's bounding box (a whole CT's worth of int32
    labels would cost gigabytes; the result is the same). Ties go to the component met
    first in C order.

    Args:
      mask: ``[H, W]``, ``[I, J, K]`` or any number of dimensions; nonzero is foreground.
      connectivity: neighbours sharing up to this many axes: in 2D 1 (4-neighbours) or
        2 (8-neighbours), in 3D 1 (6-neighbours) to 3 (26); ``None``: ``mask.ndim`` (all
        neighbours: 8 in 2D, 26 in 3D).
    """
    mask = np.asarray(mask)
    out = np.zeros(mask.shape, bool)
    hit = [np.flatnonzero(mask.any(axis=tuple(a for a in range(mask.ndim) if a != ax))) for ax in range(mask.ndim)]
    if any(len(h) == 0 for h in hit):
        return out
    box = tuple(slice(h[0], h[-1] + 1) for h in hit)
    structure = ndimage.generate_binary_structure(mask.ndim, mask.ndim if connectivity is None else connectivity)
    lab, n = ndimage.label(mask[box], structure=structure)
    if n <= 1:
        out[box] = lab > 0
        return out
    sizes = np.bincount(lab.ravel())
    sizes[0] = 0
    out[box] = lab == int(np.argmax(sizes))
    return out
