"""Signed-distance primitives of the parametric phantom (JAX, mm): round cones, tubes,
smooth union, ellipses."""

from __future__ import annotations

import jax.numpy as jnp


def round_cones(p, a, b, r1, r2):
    """Exact signed distance ``[S, ...]`` from points ``p [..., 3]`` to the round cones
    (spheres ``(a, r1)``, ``(b, r2)`` and their tangent cone) of ``S`` segments ``a, b [S, 3]``.

    Segments lead and the three coordinates are separate arrays (dot products written out):
    with the points innermost XLA:CPU vectorises over points, ~5x faster than a trailing
    axis of ``S`` segments and 3 coordinates (same formulas; the robot loop calls this twice
    a frame).
    """
    ba = b - a
    l2 = jnp.sum(ba * ba, -1)
    rr = r1 - r2
    # a2 > 0 unless one end sphere contains the other; keep it positive (1e-3 of l2)
    # so a degenerate segment falls back to its bigger sphere instead of NaN.
    a2 = jnp.maximum(l2 - rr * rr, 1e-3 * l2)
    il2 = 1.0 / l2

    def seg(v):  # [S] -> [S, 1, ..., 1], broadcasting against the points' shape
        return v.reshape(v.shape + (1,) * (p.ndim - 1))

    l2, rr, a2, il2, r1, r2 = map(seg, (l2, rr, a2, il2, r1, r2))
    pa = [p[..., i] - seg(a[:, i]) for i in range(3)]
    bas = [seg(ba[:, i]) for i in range(3)]
    yv = pa[0] * bas[0] + pa[1] * bas[1] + pa[2] * bas[2]
    zv = yv - l2
    x2 = sum((pa[i] * l2 - bas[i] * yv) ** 2 for i in range(3))
    y2 = yv * yv * l2
    z2 = zv * zv * l2
    kk = jnp.sign(rr) * rr * rr * x2
    d_b = jnp.sqrt(x2 + z2) * il2 - r2
    d_a = jnp.sqrt(x2 + y2) * il2 - r1
    d_c = (jnp.sqrt(x2 * a2 * il2) + yv * rr) * il2 - r1
    return jnp.where(jnp.sign(zv) * a2 * z2 > kk, d_b, jnp.where(jnp.sign(yv) * a2 * y2 < kk, d_a, d_c))


def tube_sdf(p, nodes, radius):
    """``[...]`` signed distance from ``p [..., 3]`` to the tube through ``nodes [N, 3]``
    with radii ``radius [N]``."""
    d = round_cones(jnp.asarray(p, jnp.float32), nodes[:-1], nodes[1:], radius[:-1], radius[1:])
    return jnp.min(d, 0)


def smin(a, b, k):
    """Polynomial smooth minimum with blend width ``k`` mm (rounds the bifurcation crotch)."""
    h = jnp.maximum(k - jnp.abs(a - b), 0.0) / k
    return jnp.minimum(a, b) - h * h * k * 0.25


def ellipse_sdf(dx, dz, a, b):
    """Approximate signed distance to an axis-aligned ellipse (exact on the axes), mm."""
    return (jnp.sqrt((dx / a) ** 2 + (dz / b) ** 2) - 1.0) * jnp.minimum(a, b)
