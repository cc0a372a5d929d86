"""Farthest-point sampling in JAX (paper Sec. II-D: thin the boundary points to a fixed count)."""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from inrjax.mesh.volume import MeshingError


@partial(jax.jit, static_argnames=("k",))
def farthest_point_sampling(
    points: jax.Array, k: int, mask: jax.Array | None = None, start: int | jax.Array = 0
) -> tuple[jax.Array, jax.Array]:
    """Greedy farthest-point sampling of ``k`` points; one ``lax.fori_loop``, jit-able, vmap-able.

    Each step takes the point farthest from those already taken, so the taken set has the
    max-min property: its smallest pairwise distance is at least the largest distance from
    any input point to the set (a 2-approximation of the k-centre cover).

    Args:
      points: ``[N, D]`` float points (mm).
      k: number of points to take (static).
      mask: optional ``[N]`` bool, True for real points (padding is never taken).
      start: index of the first point taken (must be a real point).
    Returns:
      ``(indices [k] int32, spacing [k] float)``: ``spacing[i]`` is the distance of point ``i``
      to the points taken before it (``inf`` for the first). If fewer than ``k`` real points
      exist, the remaining steps repeat an already taken index with ``spacing`` 0.
    """
    points = jnp.asarray(points)
    n = points.shape[0]
    if mask is None:
        mask = jnp.ones((n,), bool)
    # Padding gets -1 so argmax prefers any real point, even one already taken (distance 0).
    d0 = jnp.where(mask, jnp.inf, -1.0).astype(points.dtype)
    idx0 = jnp.zeros((k,), jnp.int32).at[0].set(jnp.asarray(start, jnp.int32))
    sp0 = jnp.zeros((k,), points.dtype).at[0].set(jnp.inf)

    def body(i, carry):
        dist, idx, sp = carry
        last = points[idx[i - 1]]
        d = jnp.sum((points - last) ** 2, axis=-1)
        dist = jnp.where(mask, jnp.minimum(dist, d), -1.0)
        j = jnp.argmax(dist).astype(jnp.int32)
        return dist, idx.at[i].set(j), sp.at[i].set(jnp.sqrt(jnp.maximum(dist[j], 0.0)))

    _, idx, sp = jax.lax.fori_loop(1, k, body, (d0, idx0, sp0))
    return idx, sp


def fps_numpy(points: np.ndarray, k: int, start: int = 0) -> np.ndarray:
    """Host wrapper: ``[k]`` int64 indices of :func:`farthest_point_sampling` (float32 on device).

    Raises:
      MeshingError: if ``k`` is not in ``[1, N]``.
    """
    points = np.asarray(points)
    if points.ndim != 2 or not 1 <= k <= len(points):
        raise MeshingError(f"fps: need points [N, D] with 1 <= k <= N, got {list(points.shape)} and k={k}")
    # Centre first so float32 keeps sub-micrometre precision on world coordinates.
    centred = (points - points.mean(axis=0)).astype(np.float32)
    idx, _ = farthest_point_sampling(jnp.asarray(centred), k, start=start)
    return np.asarray(idx, np.int64)
