"""Robot control as pure ``init / update`` functions: Cartesian impedance with a constant
contact force along the probe axis, and visual servoing on the segmenter's aorta mask.

Impedance (runs every physics step, metres / newtons):
  the commanded wrench at the probe tip is

    F = K (x_d - x) - D v + f_d z_P,        M = K_r rot(R_d R^T) - D_r w,
    tau = J^T [F; M] + qfrc_bias + N (k_n (q_0 - q) - d_n qd),

  with ``K = R_d diag(k_t, k_t, k_a) R_d^T`` (``k_a`` = 200 N/m along the probe axis z_P,
  ``f_d`` = 5 N pushing into the body), gravity/Coriolis compensated by ``qfrc_bias`` and a
  null-space posture term (``N = I - J^T (J J^T + l I)^-1 J``). This is the KUKA
  "Cartesian impedance with constant force overlay" the paper uses. So that the probe
  *rides* the breathing abdomen instead of being pulled back to a fixed height (which with
  200 N/m and 10-20 mm of breathing would swing the force by 2-4 N), the axial component of
  the set-point leaks toward the probe with time constant ``axis_tau_s``: the static
  contact force is exactly ``f_d`` and the 200 N/m spring only resists fast motion.

Visual servo (runs once per ultrasound frame, mm):
  the aorta centroid of each mask is taken to world lateral coordinates (so the track does
  not depend on where the probe was when the frame was taken), the tracked centre is the
  median of the last ``history`` accepted centroids (one or two bad frames do not move it),
  a centroid more than ``gate_mm`` from the track is rejected unless ``history`` such
  rejections come in a row (then the track restarts there), the probe set-point moves
  laterally by ``gain`` times the tracked error (clipped) and longitudinally by one step,
  and the sweep stops after ``stop_after`` consecutive frames without aorta.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

from sim.robot.model import rotation_vector


# --------------------------------------------------------------------------------------
# Cartesian impedance in the probe frame
# --------------------------------------------------------------------------------------


@struct.dataclass
class ImpedanceConfig:
    """Gains of the Cartesian impedance controller (all arrays/floats, so vmap-able).

    Attributes:
      force_n: constant contact force along +z_P (into the body), N (paper: 5 N).
      k_axis: stiffness along the probe axis, N/m (paper: 200 N/m).
      k_trans: stiffness along P x / P y (lateral, longitudinal), N/m.
      k_rot: rotational stiffness, N m / rad.
      d_axis, d_trans: translational damping along / across the axis, N s / m.
      d_rot: rotational damping, N m s / rad.
      axis_tau_s: time constant of the axial set-point leak toward the probe, s.
      k_null, d_null: null-space posture stiffness (N m / rad) and damping (N m s / rad).
      null_reg: Tikhonov term of the null-space projector (dimensionless, J in m and rad).
    """

    force_n: float = 5.0
    k_axis: float = 200.0
    k_trans: float = 2000.0  # stiff enough that 1 N of skin-slope push costs 0.5 mm
    k_rot: float = 60.0  # 1 deg of tilt per ~1 N m of disturbance
    d_axis: float = 10.0  # light: the contact itself damps the axis
    d_trans: float = 120.0  # ~0.7 of critical for ~3 kg effective tip mass at 2000 N/m
    d_rot: float = 4.0
    axis_tau_s: float = 0.05  # well under the ~4 s breathing period
    k_null: float = 8.0
    d_null: float = 1.5
    null_reg: float = 1e-3


@struct.dataclass
class ImpedanceState:
    """Set-point of the probe tip in ``W``: position ``x_d [3]`` (m), rotation ``R_d [3, 3]``,
    posture ``q0 [nv]`` (rad)."""

    x_d: jax.Array
    R_d: jax.Array
    q0: jax.Array


def impedance_init(W_T_P: jax.Array, q0: jax.Array) -> ImpedanceState:
    """Start holding the pose ``W_T_P [4, 4]`` (m) with posture ``q0 [nv]``."""
    return ImpedanceState(x_d=W_T_P[:3, 3], R_d=W_T_P[:3, :3], q0=q0)


def impedance_update(
    cfg: ImpedanceConfig,
    state: ImpedanceState,
    W_T_P: jax.Array,
    jac: jax.Array,
    q: jax.Array,
    qd: jax.Array,
    bias: jax.Array,
    dt_s: float | jax.Array,
) -> tuple[ImpedanceState, jax.Array]:
    """One control step.

    Args:
      cfg: gains.
      state: set-point.
      W_T_P: ``[4, 4]`` current probe-tip pose, m.
      jac: ``[6, nv]`` tip Jacobian (rows: linear m/rad, angular), W.
      q, qd: ``[nv]`` joint positions (rad) and velocities (rad/s).
      bias: ``[nv]`` ``qfrc_bias`` (gravity + Coriolis), N m.
      dt_s: control period, s (for the axial set-point leak).
    Returns:
      ``(state, tau [nv])``: the leaked set-point and the joint torques, N m.
    """
    x, R = W_T_P[:3, 3], W_T_P[:3, :3]
    z = state.R_d[:, 2]
    # axial set-point leak (exact discretisation of a first-order lag)
    a = 1.0 - jnp.exp(-dt_s / cfg.axis_tau_s)
    x_d = state.x_d + a * jnp.dot(x - state.x_d, z) * z
    twist = jac @ qd
    v, w = twist[:3], twist[3:]
    Pz = jnp.outer(z, z)
    Pt = jnp.eye(3) - Pz
    F = (cfg.k_trans * Pt + cfg.k_axis * Pz) @ (x_d - x)
    F = F - (cfg.d_trans * Pt + cfg.d_axis * Pz) @ v + cfg.force_n * R[:, 2]
    M = cfg.k_rot * rotation_vector(state.R_d @ R.T) - cfg.d_rot * w
    tau = jac.T @ jnp.concatenate([F, M]) + bias
    nv = q.shape[0]
    JJt = jac @ jac.T + cfg.null_reg * jnp.eye(6)
    N = jnp.eye(nv) - jac.T @ jnp.linalg.solve(JJt, jac)
    tau = tau + N @ (cfg.k_null * (state.q0 - q) - cfg.d_null * qd)
    return state.replace(x_d=x_d), tau


def move_setpoint(state: ImpedanceState, delta_m: jax.Array) -> ImpedanceState:
    """Shift the set-point by ``delta_m [3]`` (W, m), dropping any axial component so that
    servo steps never change the contact force."""
    z = state.R_d[:, 2]
    return state.replace(x_d=state.x_d + delta_m - jnp.dot(delta_m, z) * z)


# --------------------------------------------------------------------------------------
# Visual servoing on the aorta mask
# --------------------------------------------------------------------------------------


@struct.dataclass
class ServoConfig:
    """Visual-servo parameters.

    Attributes:
      gain: fraction of the tracked lateral error corrected per frame (0..1).
      max_lateral_mm: clip of the lateral correction per frame, mm.
      step_mm: longitudinal step per frame along the sweep direction, mm.
      gate_mm: a centroid this far from the track is an outlier, mm.
      min_area_px: fewer mask pixels than this = no aorta in the frame.
      stop_after: consecutive frames without aorta that end the sweep.
      history: number of centroids the tracked centre is the median of (static).
    """

    gain: float = 0.6
    max_lateral_mm: float = 2.0  # 20 mm/s at 10 Hz: faster than the aorta curves
    step_mm: float = 0.4  # 4 mm/s at 10 Hz
    gate_mm: float = 8.0  # about half an aortic diameter
    min_area_px: float = 8.0
    stop_after: int = 10
    history: int = struct.field(pytree_node=False, default=5)


@struct.dataclass
class ServoState:
    """Tracker state.

    Attributes:
      buf: ``[history]`` accepted centroids, world lateral mm (NaN = empty).
      ptr: next ring-buffer slot.
      rejected: consecutive gated-out centroids.
      missing: consecutive frames without aorta (counted once the aorta has been seen).
      seen: the aorta has been seen at least once.
      stopped: the end condition has fired (latched).
    """

    buf: jax.Array
    ptr: jax.Array
    rejected: jax.Array
    missing: jax.Array
    seen: jax.Array
    stopped: jax.Array


@struct.dataclass
class ServoOutput:
    """Per-frame servo output: lateral / longitudinal set-point moves (mm), the raw
    centroid's lateral offset from the image centre (mm, NaN without aorta), whether the
    frame showed aorta, and the latched stop flag."""

    lateral_mm: jax.Array
    longitudinal_mm: jax.Array
    centroid_offset_mm: jax.Array
    has_aorta: jax.Array
    stopped: jax.Array


def servo_init(cfg: ServoConfig) -> ServoState:
    return ServoState(
        buf=jnp.full((cfg.history,), jnp.nan, jnp.float32), ptr=jnp.int32(0),
        rejected=jnp.int32(0), missing=jnp.int32(0), seen=jnp.bool_(False),
        stopped=jnp.bool_(False),
    )


def mask_centroid(mask: jax.Array, col_mm: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Lateral centroid of a mask.

    Args:
      mask: ``[H, W]`` (bool or int, > 0 = aorta).
      col_mm: ``[W]`` lateral coordinate of each column in the probe frame (P x), mm.
    Returns:
      ``(x_mm, area_px)``: centroid (NaN when empty) and pixel count.
    """
    m = (mask > 0).astype(jnp.float32)
    area = m.sum()
    x = (m.sum(0) * col_mm).sum() / jnp.maximum(area, 1.0)
    return jnp.where(area > 0, x, jnp.nan), area


def servo_update(
    cfg: ServoConfig,
    state: ServoState,
    mask: jax.Array,
    col_mm: jax.Array,
    probe_lateral_mm: jax.Array,
    active: jax.Array,
) -> tuple[ServoState, ServoOutput]:
    """One frame of visual servoing.

    Args:
      mask: ``[H, W]`` segmenter output (> 0 = aorta).
      col_mm: ``[W]`` lateral probe-frame coordinate of each image column, mm
        (0 = the image centre column, on the probe axis).
      probe_lateral_mm: the probe tip's coordinate along the sweep's lateral axis, mm
        (any fixed origin: only differences matter).
      active: this frame counts (probe in contact, button held in breath-hold mode); an
        inactive frame changes nothing and moves nothing.
    Returns:
      ``(state, out)``.
    """
    x_img, area = mask_centroid(mask, col_mm)
    has = area >= cfg.min_area_px
    x_w = probe_lateral_mm + x_img
    track = jnp.nanmedian(state.buf)
    empty = jnp.all(jnp.isnan(state.buf))
    inlier = empty | (jnp.abs(x_w - track) <= cfg.gate_mm)
    restart = (~inlier) & (state.rejected + 1 >= cfg.history)
    accept = has & (inlier | restart) & active
    buf = jnp.where(restart & active & has, jnp.full_like(state.buf, jnp.nan), state.buf)
    buf = jnp.where(accept, buf.at[state.ptr].set(x_w), buf)
    ptr = jnp.where(accept, (state.ptr + 1) % cfg.history, state.ptr)
    rejected = jnp.where(active & has, jnp.where(accept, 0, state.rejected + 1), state.rejected)
    seen = state.seen | (has & active)
    missing = jnp.where(active & seen, jnp.where(has, 0, state.missing + 1), state.missing)
    stopped = state.stopped | (missing >= cfg.stop_after)
    track = jnp.nanmedian(buf)
    err = jnp.where(jnp.isnan(track), 0.0, track - probe_lateral_mm)
    go = active & ~stopped
    lateral = jnp.where(go & seen, jnp.clip(cfg.gain * err, -cfg.max_lateral_mm, cfg.max_lateral_mm), 0.0)
    longitudinal = jnp.where(go, cfg.step_mm, 0.0)
    new = ServoState(buf=buf, ptr=ptr, rejected=rejected, missing=missing, seen=seen, stopped=stopped)
    out = ServoOutput(
        lateral_mm=lateral, longitudinal_mm=longitudinal,
        centroid_offset_mm=jnp.where(has, x_img, jnp.nan), has_aorta=has, stopped=stopped,
    )
    return new, out
