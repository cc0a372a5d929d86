"""Dense evaluation of a trained field on an axis-aligned world grid, in chunks.

A 256^3 grid is 16.7 M points; evaluating it at once would hold every layer's
activations for all of them. Points are instead generated and evaluated one fixed
-size chunk at a time by one compiled function, and only the outputs (intensity
and foreground probability, float32) are kept on the host. Volumes come back in the
``[nx, ny, nz]`` layout of :class:`inrjax.grid.Grid`.
"""

from __future__ import annotations

import functools
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from inrjax.grid import Grid


@functools.lru_cache(maxsize=8)
def make_evaluator(apply: Callable, chunk: int = 65536, supersample: int = 1):
    """Compile ``eval(params, center, half, grid_arrays, start) -> (intensity [chunk], prob [chunk, M])``.

    The chunk's voxel centres are computed on the device from ``start`` (the first
    flat index), so no coordinate array crosses from the host. With ``supersample = s > 1``
    each voxel's value is the mean over an ``s x s x s`` lattice of points spread evenly over
    the voxel (offsets ``((0.5 + a) / s - 0.5) * spacing``, ``a = 0..s-1`` per axis): the
    voxel's average (partial-volume) intensity and class probabilities, not the field at its
    centre. A field much sharper than the grid, whose wall wiggles within a voxel, then gives
    a smooth iso-surface instead of an aliased one. Costs ``s^3`` evaluations per voxel; the
    points are looped over, so memory stays that of one chunk.
    """
    s = int(supersample)
    if s < 1:
        raise ValueError(f"supersample: must be an integer >= 1, got {supersample}")
    sub = (jnp.arange(s, dtype=jnp.float32) + 0.5) / s - 0.5
    lattice = jnp.stack(jnp.meshgrid(sub, sub, sub, indexing="ij"), -1).reshape(-1, 3)  # [s^3, 3], voxels

    @jax.jit
    def evaluate(params, center, half, origin, spacing, shape, start):
        idx = start + jnp.arange(chunk)
        k = idx % shape[2]
        j = (idx // shape[2]) % shape[1]
        i = idx // (shape[1] * shape[2])
        world = origin + jnp.stack([i, j, k], -1).astype(jnp.float32) * spacing

        def at(offset):
            intensity, logits = apply(params, (world + offset * spacing - center) / half)
            return intensity, jax.nn.softmax(logits, -1)

        if s == 1:
            return at(jnp.zeros(3, jnp.float32))

        def add(n, acc):
            it, pr = at(lattice[n])
            return acc[0] + it, acc[1] + pr

        first = jax.tree.map(lambda v: v.astype(jnp.float32), at(lattice[0]))  # float32 sums
        it, pr = jax.lax.fori_loop(1, s**3, add, first)
        return it / s**3, pr / s**3

    return evaluate


@functools.lru_cache(maxsize=8)
def _point_evaluator(apply: Callable):
    return jax.jit(apply)


def evaluate_points(apply: Callable, params, points_unit: np.ndarray, chunk: int = 65536):
    """The field at arbitrary points ``[K, 3]`` (already in [-1, 1]^3), ``chunk`` at a time.

    Every call compiles for the one shape ``[chunk, 3]`` (the last chunk is padded), so any
    number of points costs one compile and bounded device memory.

    Returns:
      ``(intensity [K] float32, logits [K, M] float32)``.
    """
    evaluate = _point_evaluator(apply)
    pts = np.asarray(points_unit, np.float32).reshape(-1, 3)
    n = len(pts)
    if n == 0:
        raise ValueError("evaluate_points: no points")
    its, lgs = [], []
    for start in range(0, n, chunk):
        part = pts[start:start + chunk]
        padded = np.pad(part, ((0, chunk - len(part)), (0, 0)))
        it, lg = jax.device_get(evaluate(params, padded))
        its.append(np.asarray(it[: len(part)], np.float32))
        lgs.append(np.asarray(lg[: len(part)], np.float32))
    return np.concatenate(its), np.concatenate(lgs)


def sample_field(apply: Callable, params, center_mm, half_extent_mm, grid: Grid, chunk: int = 65536,
                 supersample: int = 1):
    """Evaluate the field at every voxel centre of ``grid`` (or, with ``supersample > 1``, average
    it over each voxel: :func:`make_evaluator`).

    Returns:
      ``(intensity [X, Y, Z] float32, probs [X, Y, Z, M] float32)`` (class probabilities).
    """
    evaluate = make_evaluator(apply, chunk, supersample)
    n = grid.num_voxels
    args = (
        params, jnp.asarray(center_mm, jnp.float32), jnp.asarray(half_extent_mm, jnp.float32),
        jnp.asarray(grid.origin_mm, jnp.float32), jnp.asarray(grid.spacing_mm, jnp.float32),
        jnp.asarray(grid.shape, jnp.int32),
    )
    intensity = np.empty(n, np.float32)
    probs = None
    for start in range(0, n, chunk):
        it, pr = jax.device_get(evaluate(*args, jnp.asarray(start, jnp.int32)))
        stop = min(start + chunk, n)
        if probs is None:
            probs = np.empty((n, pr.shape[-1]), np.float32)
        intensity[start:stop] = it[: stop - start]
        probs[start:stop] = pr[: stop - start]
    return intensity.reshape(grid.shape), probs.reshape(grid.shape + (probs.shape[-1],))
