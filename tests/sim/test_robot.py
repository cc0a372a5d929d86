"""The iiwa 14 model: MJCF kinematics = DH kinematics, MJX step = C MuJoCo step, mount."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx

from sim.robot import model as R


@pytest.fixture(scope="module")
def rb():
    return R.load_model()


@pytest.fixture(scope="module")
def ik():
    return jax.jit(R.solve_ik)


def _random_q(n, seed=0):
    return np.random.default_rng(seed).uniform(-R.Q_LIMIT, R.Q_LIMIT, (n, R.NJ))


def test_mjcf_matches_datasheet(rb):
    m = rb.mj_model
    np.testing.assert_allclose(m.jnt_range[:, 1], R.Q_LIMIT, atol=1e-9)
    np.testing.assert_allclose(m.jnt_range[:, 0], -R.Q_LIMIT, atol=1e-9)
    arm = m.body_mass[1:].sum()  # everything but the world body
    assert 20.0 < arm < 35.0  # iiwa 14 is ~30 kg; plus a 0.45 kg probe
    assert (m.dof_damping > 0).all() and (m.dof_armature > 0).all()
    # straight up: the flange sits at 0.36 + 0.42 + 0.40 + 0.126 = 1.306 m
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    np.testing.assert_allclose(d.site_xpos[rb.flange_site], [0, 0, 1.306], atol=1e-9)


def test_c_fk_equals_dh_within_0p1mm(rb):
    m, d = rb.mj_model, mujoco.MjData(rb.mj_model)
    dh = jax.jit(jax.vmap(R.dh_fk))
    qs = _random_q(200)
    T_dh = np.asarray(dh(jnp.asarray(qs, jnp.float32)))
    for q, Td in zip(qs, T_dh):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        T = R.site_pose(d.site_xpos[rb.flange_site], d.site_xmat[rb.flange_site])
        assert np.abs(T[:3, 3] - Td[:3, 3]).max() < 1e-4  # 0.1 mm
        assert np.abs(T[:3, :3] - Td[:3, :3]).max() < 1e-5


def test_probe_mount(rb):
    E_T_P = R.E_T_P_mm(rb)
    expect = np.diag([-1.0, -1.0, 1.0, 1.0])  # turned 180 deg about the flange axis
    expect[2, 3] = 160.0  # tip 160 mm out along the flange axis
    np.testing.assert_allclose(E_T_P, expect, atol=1e-9)


def test_ik_reaches_probe_down_pose(rb, ik):
    tgt = R.probe_down_pose(jnp.array([0.62, 0.08, 0.21]))
    E = jnp.asarray(rb.E_T_P, jnp.float32)
    q = ik(tgt, E)
    assert (np.abs(np.asarray(q)) < R.Q_LIMIT).all()
    assert float(jnp.abs(R.pose_error(R.dh_fk(q) @ E, tgt)).max()) < 1e-4


def test_mjx_step_equals_c_step_in_contact(rb, ik):
    """One mjx.step from a state with the probe pressed 0.8 mm into the skin plane (contact
    active), random velocities and torques, equals C mj_step to 1e-5 (float64); MJX's
    forward kinematics (site poses) equals C's and hence the DH kinematics."""
    m = rb.mj_model
    E = jnp.asarray(rb.E_T_P, jnp.float32)
    q = np.asarray(ik(R.probe_down_pose(jnp.array([0.6, 0.0, 0.1992])), E))
    rng = np.random.default_rng(0)
    d = mujoco.MjData(m)
    d.qpos[:] = q + rng.normal(0, 0.002, 7)  # rad
    d.qvel[:] = rng.normal(0, 0.05, 7)  # rad/s
    d.ctrl[:] = rng.normal(0, 2.0, 7)  # N m
    d.mocap_pos[rb.skin_mocap] = [0.6, 0.0, 0.2]
    d.mocap_quat[rb.skin_mocap] = [1.0, 0.0, 0.0, 0.0]
    mujoco.mj_forward(m, d)
    assert d.ncon > 0 and (d.efc_force[: d.nefc] > 0).any()
    with jax.enable_x64(True):
        mx = mjx.put_model(m)
        dx = mjx.put_data(m, d)
        dx = jax.jit(mjx.step)(mx, dx)
        qpos, qvel = np.asarray(dx.qpos), np.asarray(dx.qvel)
        site_xpos = np.asarray(dx.site_xpos)  # kinematics of the pre-step state
    np.testing.assert_allclose(site_xpos, d.site_xpos, atol=1e-9)
    mujoco.mj_step(m, d)
    np.testing.assert_allclose(qpos, d.qpos, atol=1e-5)
    np.testing.assert_allclose(qvel, d.qvel, atol=1e-5)


def test_all_collisions_model_loads_in_mjx():
    rb = R.load_model(collisions="all")
    assert (rb.mj_model.geom_contype > 0).sum() >= 9  # 7 links, table, abdomen
    assert isinstance(rb.mjx_model, mjx.Model)


def test_one_newton_iteration_solves_the_probe_contact(rb, ik):
    """The MJCF's solver settings (1 iteration, 4 line-search steps: fast on a GPU) give the
    converged contact solution: the accelerations of 100 iterations, from a state with the
    probe pressed into the skin, random velocities and torques."""
    E = jnp.asarray(rb.E_T_P, jnp.float32)
    q = np.asarray(ik(R.probe_down_pose(jnp.array([0.6, 0.0, 0.1992])), E))
    qacc = {}
    for iters, ls in [(None, None), (100, 50)]:
        m = R.load_model(solver_iterations=iters, ls_iterations=ls).mj_model
        assert m.opt.iterations == (iters or 1)
        d = mujoco.MjData(m)
        d.qpos[:] = q + 0.001  # rad
        d.qvel[:] = 0.05  # rad/s
        d.ctrl[:] = [1.0, -2.0, 0.5, 1.5, -0.5, 0.3, 0.1]  # N m
        d.mocap_pos[rb.skin_mocap] = [0.6, 0.0, 0.2]
        d.mocap_quat[rb.skin_mocap] = [1.0, 0.0, 0.0, 0.0]
        mujoco.mj_forward(m, d)
        assert d.ncon > 0 and (d.efc_force[: d.nefc] > 0).any()
        qacc[iters] = d.qacc.copy()
    np.testing.assert_allclose(qacc[None], qacc[100], rtol=1e-6, atol=1e-6)
    with pytest.raises(ValueError, match="iterations"):
        R.load_model(solver_iterations=0)
