"""A non-rigid breathing displacement: smooth in space, driven by the breathing state and its rate.

``motion.nonrigid`` (issue 35) extends the motion model's displacement of frame ``i``'s point
``p`` (:mod:`inrjax.inr.motion`) from the translation ``s_i w + delta_i`` to

    D_i(p) = s_i (w + A(x)) + r_i B(x) + delta_i,     x = p normalised to the fit's box [-1, 1]^3,

with ``s_i`` the breathing state (mm), ``r_i`` its rate (mm/s, the probe trace's time
derivative: a phase-lagged part of the motion, i.e. hysteresis, is ``-lag ds/dt`` to first
order) and ``A``, ``B`` ``[3]`` fields (mm per mm, mm per mm/s) that vary over the box: the
depth and craniocaudal gradients of the anatomy's motion and its rotation. Each is a uniform
cubic B-spline on ``n^3`` control points (a tensor product; cubic B-splines reproduce linear
fields exactly, so a rotation's linear displacement costs nothing), bounded per component by
``bound * tanh(. / bound)``. The fit knows nothing of the simulator's model: only the form.

Evaluated densely (every point against every control point, ``[B, n]`` weights per axis):
with ``n = 5`` that is 125 control points, a few hundred FLOPs a point beside the SIREN's
hundreds of thousands, and no gather.

Regularised by the squared differences of neighbouring control points (a membrane energy:
the field's gradient, per (mm/mm)^2 between controls) plus a small L2, so it stays smooth; and
for invertibility by :func:`fold_penalty`: the map ``p -> p - D(p)`` cannot fold while ``D`` is a
contraction, and a cubic B-spline's slope along an axis is bounded by its largest control
difference over the control spacing, so that bound (at the sweep's largest state and rate) is
held under ``margin`` (0.5: ``det(I - dD/dp) >= (1 - 0.5)^3`` wherever it holds). It costs
nothing while the fields are gentle. The determinant itself is checked after the fit
(:func:`min_jacobian_det`, in ``metrics.json``).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np


def bspline_basis(x: jnp.ndarray, num_points: int) -> jnp.ndarray:
    """``[..., n]`` uniform cubic B-spline weights of ``n`` control points over ``x [...]`` in
    [-1, 1] (clipped to it: constant beyond the box); they sum to 1."""
    t = (jnp.clip(x, -1.0, 1.0) + 1.0) * 0.5 * (num_points - 3)
    d = jnp.abs(t[..., None] - (jnp.arange(num_points, dtype=jnp.float32) - 1.0))
    inner = 2.0 / 3.0 - d**2 + 0.5 * d**3
    outer = (2.0 - d) ** 3 / 6.0
    return jnp.where(d < 1.0, inner, jnp.where(d < 2.0, outer, 0.0))


def spline_field(coeffs: jnp.ndarray, unit: jnp.ndarray, bound: float) -> jnp.ndarray:
    """``[B, 3]`` bounded field of control values ``coeffs [n, n, n, 3]`` at ``unit [B, 3]``."""
    n = coeffs.shape[0]
    bx, by, bz = (bspline_basis(unit[..., k], n) for k in range(3))
    raw = jnp.einsum("bi,bj,bk,ijkc->bc", bx, by, bz, coeffs)
    return bound * jnp.tanh(raw / bound)


def init_params(num_points: int, hysteresis: bool) -> dict:
    """Zero fields: ``{"A": [n, n, n, 3]}`` and, with ``hysteresis``, ``"B"``."""
    p = {"A": jnp.zeros((num_points,) * 3 + (3,), jnp.float32)}
    if hysteresis:
        p["B"] = jnp.zeros((num_points,) * 3 + (3,), jnp.float32)
    return p


def displacement_mm(params: dict, unit: jnp.ndarray, state_mm: jnp.ndarray, rate_mm_s: jnp.ndarray,
                    bound: float) -> jnp.ndarray:
    """``[B, 3]`` the spatially varying part ``s A(x) + r B(x)`` (mm) at ``unit [B, 3]`` for
    states ``state_mm [B]`` and rates ``rate_mm_s [B]``."""
    out = state_mm[..., None] * spline_field(params["A"], unit, bound)
    if "B" in params:
        out = out + rate_mm_s[..., None] * spline_field(params["B"], unit, bound)
    return out


def regulariser(params: dict, smooth: jnp.ndarray, l2: float = 1e-3) -> jnp.ndarray:
    """``smooth`` x the mean squared difference of neighbouring controls (all axes, all fields)
    plus ``l2 * smooth`` x their mean square."""
    total = jnp.zeros((), jnp.float32)
    for c in params.values():
        diffs = [jnp.mean(jnp.diff(c, axis=a) ** 2) for a in range(3)]
        total = total + sum(diffs) + l2 * jnp.mean(c**2)
    return smooth * total


def fold_penalty(params: dict, state_max_mm: jnp.ndarray, rate_max_mm_s: jnp.ndarray, half_extent_mm: jnp.ndarray,
                 margin: float = 0.5, weight: float = 100.0) -> jnp.ndarray:
    """``weight`` x the mean squared excess over ``margin`` of the fields' slope bound
    ``state_max |dA| / h + rate_max |dB| / h`` (per control difference and component; ``h`` the
    control spacing in mm along that axis, ``half_extent_mm [3]`` the box's half size)."""
    n = params["A"].shape[0]
    total = jnp.zeros((), jnp.float32)
    for axis in range(3):
        h = 2.0 * half_extent_mm[axis] / (n - 3)
        slope = state_max_mm * jnp.abs(jnp.diff(params["A"], axis=axis)) / h
        if "B" in params:
            slope = slope + rate_max_mm_s * jnp.abs(jnp.diff(params["B"], axis=axis)) / h
        total = total + jnp.mean(jnp.maximum(slope - margin, 0.0) ** 2)
    return weight * total


def min_jacobian_det(params: dict, state_mm: float, rate_mm_s: float, bound: float,
                     half_extent_mm: np.ndarray, num: int = 9) -> float:
    """Smallest ``det(I - dD/dp)`` of the field's part of the map at ``state_mm`` and ``rate_mm_s``
    over a ``num^3`` lattice of the box (``half_extent_mm [3]``: mm per unit); > 0: fold-free there."""
    g = jnp.linspace(-1.0, 1.0, num)
    unit = jnp.stack(jnp.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    scale = jnp.asarray(half_extent_mm, jnp.float32)

    def d_of_p(u):  # displacement (mm) as a function of the point in mm
        return displacement_mm(params, (u / scale)[None], jnp.full((1,), state_mm), jnp.full((1,), rate_mm_s),
                               bound)[0]

    jac = jax.vmap(jax.jacfwd(d_of_p))(unit * scale)
    return float(jnp.min(jnp.linalg.det(jnp.eye(3) - jac)))
