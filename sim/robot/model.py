"""The KUKA LBR iiwa 14 R820 with a convex probe: model loading, kinematics, ``E_T_P``.

MuJoCo (and everything in this module except :func:`E_T_P_mm` and
:data:`W_T_PATIENT_MM`) works in metres; :mod:`sim.robot.rollout` converts to mm at the
``Sweep`` boundary (DESIGN.md, "Units and frames").

Frames: ``W`` robot base (z up), ``E`` flange (DH frame 7), ``P`` probe tip (centre of
the transducer face, z into the body, x = image columns, y = elevation; the frame of
:mod:`inrjax.data.calibration`). The patient frame (x lateral, y head, z AP up, mm,
skin top near z = 0) is placed in ``W`` by :data:`W_T_PATIENT_MM`.

The DH table below is the published kinematics of the iiwa 14 R820 (a = 0 for every
joint); the MJCF in ``assets/iiwa14.xml`` is written so its forward kinematics equals it.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Literal

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

ASSET = Path(__file__).resolve().parent.parent / "assets" / "iiwa14.xml"

# DH parameters of the iiwa 14 R820 (standard convention, T = Rz(q) Tz(d) Rx(alpha)), m / rad.
DH_D = np.array([0.36, 0.0, 0.42, 0.0, 0.40, 0.0, 0.126])
DH_ALPHA = np.deg2rad([-90.0, 90.0, 90.0, -90.0, -90.0, 90.0, 0.0])
# Joint limits, rad (datasheet: +-170, +-120, +-170, +-120, +-170, +-120, +-175 deg).
Q_LIMIT = np.deg2rad([170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0])
NJ = 7

# Patient placement: supine on the table in front of the robot, head toward +y (W),
# patient axes parallel to W, the resting skin top (patient z = 0) 0.20 m above the
# robot base and 0.60 m in front of it. mm.
W_T_PATIENT_MM = np.array(
    [[1.0, 0.0, 0.0, 600.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 200.0], [0.0, 0.0, 0.0, 1.0]]
)

# A comfortable elbow-up seed with the probe pointing down over the table, rad.
Q_SEED = np.array([0.0, 0.55, 0.0, -1.45, 0.0, 1.15, 0.0])


def dh_transform(q: jax.Array, d: float, alpha: float) -> jax.Array:
    """One standard-DH link transform ``Rz(q) Tz(d) Rx(alpha)`` ``[4, 4]`` (a = 0)."""
    cq, sq, ca, sa = jnp.cos(q), jnp.sin(q), np.cos(alpha), np.sin(alpha)
    z, o = jnp.zeros_like(q), jnp.ones_like(q)
    return jnp.stack(
        [
            jnp.stack([cq, -sq * ca, sq * sa, z]),
            jnp.stack([sq, cq * ca, -cq * sa, z]),
            jnp.stack([z, z + sa, z + ca, z + d]),
            jnp.stack([z, z, z, o]),
        ]
    )


def dh_fk(q: jax.Array) -> jax.Array:
    """Flange pose ``W_T_E [4, 4]`` (m) of joint angles ``q [7]`` (rad), DH kinematics."""
    T = jnp.eye(4, dtype=q.dtype)
    for i in range(NJ):
        T = T @ dh_transform(q[i], DH_D[i], DH_ALPHA[i])
    return T


@dataclasses.dataclass(frozen=True)
class Robot:
    """A loaded model: the C model, its MJX copy, and the ids the loop needs.

    Attributes:
      mj_model: the ``mujoco.MjModel``.
      mjx_model: ``mjx.Model`` on the default device.
      E_T_P: ``[4, 4]`` float64 probe mount, flange -> probe tip, m.
      flange_site, tip_site: site ids of ``E`` and ``P``.
      probe_body: body id of the probe (the Jacobian body of ``P``).
      skin_mocap: mocap index of the breathing skin body.
      probe_radius_m: radius of the transducer face capsule, m.
    """

    mj_model: mujoco.MjModel
    mjx_model: mjx.Model
    E_T_P: np.ndarray
    flange_site: int
    tip_site: int
    probe_body: int
    skin_mocap: int
    probe_radius_m: float


def load_model(
    collisions: Literal["probe_only", "all"] = "probe_only",
    timestep_s: float | None = None,
    probe_radius_mm: float | None = None,
    solver_iterations: int | None = None,
    ls_iterations: int | None = None,
) -> Robot:
    """Load ``assets/iiwa14.xml`` into C MuJoCo and MJX.

    Args:
      collisions: ``"probe_only"`` keeps the single probe/skin contact pair (fast in MJX);
        ``"all"`` also lets the link capsules collide with the table and abdomen volume.
      timestep_s: physics step override, s (default: the MJCF's 2 ms).
      probe_radius_mm: transducer face radius override, mm (default 40 mm). The face's
        lowest point stays at the tip site, so ``E_T_P`` does not change.
      solver_iterations, ls_iterations: overrides of MuJoCo's constraint-solver iterations and
        line-search steps (MJCF: 1 and 4). On a GPU each is a device while loop, most of a
        latency-bound MJX step (docs/bench-history.md, 2026-12-15, eec15fb).
    """
    m = mujoco.MjModel.from_xml_path(str(ASSET))
    if timestep_s is not None:
        m.opt.timestep = timestep_s
    for name, value in (("iterations", solver_iterations), ("ls_iterations", ls_iterations)):
        if value is not None:
            if int(value) < 1:
                raise ValueError(f"{name} must be >= 1, got {value}")
            setattr(m.opt, name, int(value))
    face = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "probe_face")
    tip = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "probe_tip")
    if probe_radius_mm is not None:
        r = probe_radius_mm / 1000.0
        m.geom_size[face, 0] = r
        m.geom_pos[face, 2] = m.site_pos[tip, 2] - r
        m.geom_rbound[face] = r + m.geom_size[face, 1]
    if collisions == "all":
        for name in ["table", "abdomen"]:
            g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)
            m.geom_contype[g], m.geom_conaffinity[g] = 1, 1
        for k in range(1, NJ + 1):
            g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"link{k}")
            # links collide with the environment (bit 1) but not with each other
            m.geom_contype[g], m.geom_conaffinity[g] = 2, 1
    elif collisions != "probe_only":
        raise ValueError(f"collisions must be 'probe_only' or 'all', got {collisions!r}")
    flange = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "flange")
    probe = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "probe")
    skin = int(m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "skin")])
    return Robot(
        mj_model=m, mjx_model=mjx.put_model(m), E_T_P=_site_relative(m, flange, tip),
        flange_site=flange, tip_site=tip, probe_body=probe, skin_mocap=skin,
        probe_radius_m=float(m.geom_size[face, 0]),
    )


def _site_relative(m: mujoco.MjModel, a: int, b: int) -> np.ndarray:
    """``A_T_B [4, 4]`` between two sites of the same kinematic chain (constant), m."""
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    Ta, Tb = site_pose(d.site_xpos[a], d.site_xmat[a]), site_pose(d.site_xpos[b], d.site_xmat[b])
    return np.linalg.inv(Ta) @ Tb


def site_pose(xpos, xmat):
    """``[4, 4]`` pose from MuJoCo's site position ``[3]`` and flat rotation ``[9]`` (np or jnp)."""
    xp = jnp if isinstance(xpos, jax.Array) else np
    R = xp.reshape(xmat, (3, 3))
    top = xp.concatenate([R, xp.reshape(xpos, (3, 1))], axis=1)
    return xp.concatenate([top, xp.array([[0.0, 0.0, 0.0, 1.0]], dtype=top.dtype)], axis=0)


def E_T_P_mm(robot: Robot) -> np.ndarray:
    """The probe mount ``E_T_P`` ``[4, 4]`` float64 in mm (DESIGN.md eq. 1)."""
    T = robot.E_T_P.copy()
    T[:3, 3] *= 1000.0
    return T


def mjx_fk(robot: Robot, q: jax.Array) -> tuple[jax.Array, jax.Array]:
    """``(W_T_E, W_T_P)`` ``[4, 4]`` each (m) of joints ``q [7]`` through ``mjx.kinematics``."""
    d = mjx.make_data(robot.mjx_model).replace(qpos=q)
    d = mjx.kinematics(robot.mjx_model, d)
    return (
        site_pose(d.site_xpos[robot.flange_site], d.site_xmat[robot.flange_site]),
        site_pose(d.site_xpos[robot.tip_site], d.site_xmat[robot.tip_site]),
    )


def pose_error(T: jax.Array, T_target: jax.Array) -> jax.Array:
    """6-vector ``(dp, dr)`` taking ``T`` to ``T_target``: position m, rotation vector rad (W)."""
    dp = T_target[:3, 3] - T[:3, 3]
    Re = T_target[:3, :3] @ T[:3, :3].T
    return jnp.concatenate([dp, rotation_vector(Re)])


def rotation_vector(R: jax.Array) -> jax.Array:
    """Axis-angle vector ``[3]`` of a rotation ``[3, 3]``; small-angle safe (not near pi)."""
    v = 0.5 * jnp.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = jnp.linalg.norm(v)
    c = 0.5 * (jnp.trace(R) - 1.0)
    ang = jnp.arctan2(s, c)
    # sin(ang)/ang -> 1 as ang -> 0; 1e-9 keeps the division finite at the identity
    return v * jnp.where(s > 1e-9, ang / jnp.maximum(s, 1e-9), 1.0)


def solve_ik(
    W_T_P_target: jax.Array,
    E_T_P: jax.Array,
    q_seed: jax.Array = jnp.asarray(Q_SEED),
    iters: int = 100,
    damping: float = 1e-2,
    null_gain: float = 0.05,
) -> jax.Array:
    """Joint angles ``[7]`` (rad) putting the probe tip at ``W_T_P_target [4, 4]`` (m).

    Damped least squares on the DH kinematics (pure, jit/vmap-able), with a null-space
    pull toward ``q_seed`` to fix the elbow, and joints clipped 5 deg inside the limits.
    ``damping`` (m^2-scale Tikhonov term) bounds the step near singularities.
    """
    E_T_P = jnp.asarray(E_T_P)

    def fk_tip(q):
        return dh_fk(q) @ E_T_P

    def err(q):
        return pose_error(fk_tip(q), W_T_P_target)

    lim = jnp.asarray(Q_LIMIT - np.deg2rad(5.0))  # 5 deg margin from the hard stops

    def body(_, q):
        e = err(q)
        J = -jax.jacfwd(err)(q)  # d(pose)/dq, [6, 7]
        JJt = J @ J.T + damping**2 * jnp.eye(6)
        dq = J.T @ jnp.linalg.solve(JJt, e)
        N = jnp.eye(NJ) - J.T @ jnp.linalg.solve(JJt, J)
        dq = dq + null_gain * N @ (q_seed - q)
        return jnp.clip(q + dq, -lim, lim)

    return jax.lax.fori_loop(0, iters, body, q_seed.astype(W_T_P_target.dtype))


def probe_down_pose(tip_W_m: jax.Array) -> jax.Array:
    """``W_T_P [4, 4]`` with the probe pointing straight down at ``tip_W_m [3]`` (m), image
    columns along W x (patient lateral): the transverse view of the aorta."""
    R = jnp.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]], dtype=tip_W_m.dtype)
    top = jnp.concatenate([R, tip_W_m[:, None]], axis=1)
    return jnp.concatenate([top, jnp.array([[0.0, 0.0, 0.0, 1.0]], dtype=top.dtype)], axis=0)
