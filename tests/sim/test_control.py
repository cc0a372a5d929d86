"""Controller tests on analytic plants: a point-mass probe on a breathing surface, and a
kinematic probe over a disc-shaped aorta mask."""

import jax
import jax.numpy as jnp
import numpy as np

from sim.robot import control

DT = 0.002  # s, the physics step of the MJCF
MASS = 2.0  # kg, effective tip mass of the point-mass plant
K_SKIN = 5000.0  # N/m, penalty stiffness of the analytic skin
C_SKIN = 60.0  # N s/m, its damping
R_DOWN = jnp.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])


def _skin(t, amp_m, period_s):
    """Lujan breathing surface height (m) and velocity: b (1 - cos^4(pi t / T))."""
    c = jnp.cos(jnp.pi * t / period_s)
    s = amp_m * (1.0 - c**4)
    ds = amp_m * 4.0 * c**3 * jnp.sin(jnp.pi * t / period_s) * jnp.pi / period_s
    return s, ds


def _ride(cfg, amp_m=0.015, period_s=4.0, seconds=12.0, z0=0.003):
    """Point-mass probe (3 translational DoF, J = [I; 0]) under impedance control on the
    surface; returns times, contact force (N), probe z and surface z."""
    J = jnp.concatenate([jnp.eye(3), jnp.zeros((3, 3))])
    bias = jnp.array([0.0, 0.0, MASS * 9.81])  # qfrc_bias of a point mass: holds gravity
    T0 = jnp.eye(4).at[:3, :3].set(R_DOWN).at[2, 3].set(z0)
    st = control.impedance_init(T0, jnp.zeros(3))

    def step(carry, t):
        st, x, v = carry
        T = T0.at[:3, 3].set(x)
        st, tau = control.impedance_update(cfg, st, T, J, x, v, bias, DT)
        s, ds = _skin(t, amp_m, period_s)
        pen = s - x[2]
        fc = jnp.where(pen > 0, jnp.maximum(K_SKIN * pen + C_SKIN * (ds - v[2]), 0.0), 0.0)
        a = (tau - bias + jnp.array([0.0, 0.0, fc])) / MASS
        v = v + DT * a
        x = x + DT * v
        return (st, x, v), (fc, x[2], s)

    ts = jnp.arange(int(seconds / DT)) * DT
    _, (fc, z, s) = jax.lax.scan(step, (st, jnp.array([0.0, 0.0, z0]), jnp.zeros(3)), ts)
    return np.asarray(ts), np.asarray(fc), np.asarray(z), np.asarray(s)


def test_impedance_rides_breathing_surface_at_5n():
    cfg = control.ImpedanceConfig()
    t, fc, z, s = _ride(cfg)
    after = t > 1.0  # contact settles within a fraction of a second
    assert abs(fc[after].mean() - 5.0) < 0.2
    assert np.mean(np.abs(fc[after] - 5.0) <= 1.0) >= 0.95
    # the probe follows the 15 mm of breathing: its height tracks the surface
    assert np.ptp(z[after]) > 0.013
    assert np.abs(z[after] - s[after]).max() < 0.003


def test_fixed_setpoint_would_not_hold_force():
    """The reason for the axial leak: a 200 N/m spring to a fixed height swings the force
    by ~k * breathing amplitude (here 3 N), outside 5 +- 1 N."""
    cfg = control.ImpedanceConfig(axis_tau_s=1e6)
    t, fc, _, _ = _ride(cfg)
    after = t > 1.0
    assert np.ptp(fc[after]) > 2.5


def test_impedance_static_force_is_exact_and_torque_maps_through_jacobian():
    cfg = control.ImpedanceConfig()
    J = jax.random.normal(jax.random.PRNGKey(0), (6, 7))
    T = jnp.eye(4).at[:3, :3].set(R_DOWN)
    st = control.impedance_init(T, jnp.zeros(7))
    z7 = jnp.zeros(7)
    st2, tau = jax.jit(control.impedance_update)(cfg, st, T, J, z7, z7, z7, DT)
    # at the set-point, at rest: wrench = 5 N along z_P = -z_W, no moment
    wrench = jnp.array([0.0, 0.0, -5.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(tau, J.T @ wrench, atol=1e-4)
    np.testing.assert_allclose(st2.x_d, st.x_d)


def test_move_setpoint_drops_axial_component():
    T = jnp.eye(4).at[:3, :3].set(R_DOWN)
    st = control.impedance_init(T, jnp.zeros(7))
    st = control.move_setpoint(st, jnp.array([0.001, 0.002, 0.5]))
    np.testing.assert_allclose(st.x_d, [0.001, 0.002, 0.0], atol=1e-7)


# ---------------------------------------------------------------- visual servo

H, W = 48, 64
COL_MM = (jnp.arange(W) - (W - 1) / 2) * 1.0  # 1 mm per column, 0 at the centre column


def _disc(centre_col, radius_px=6.0, row=30.0):
    v, u = jnp.mgrid[0:H, 0:W]
    return ((u - centre_col) ** 2 + (v - row) ** 2 <= radius_px**2).astype(jnp.int32)


def _servo_loop(aorta_x_mm, bad_frames=(), n=40, empty_from=None):
    """Kinematic probe: moves exactly by the servo command. The aorta is a disc at world
    lateral ``aorta_x_mm``; returns per-frame probe position and outputs."""
    cfg = control.ServoConfig()
    st = control.servo_init(cfg)
    upd = jax.jit(control.servo_update, static_argnums=())
    probe = 0.0
    xs, outs = [], []
    for i in range(n):
        col = (W - 1) / 2 + (aorta_x_mm - probe)  # 1 mm per column
        mask = _disc(col)
        if i in bad_frames:
            mask = _disc(2.0)  # a bad segmentation at the image edge
        if empty_from is not None and i >= empty_from:
            mask = jnp.zeros((H, W), jnp.int32)
        st, out = upd(cfg, st, mask, COL_MM, jnp.float32(probe), jnp.bool_(True))
        probe += float(out.lateral_mm)
        xs.append(probe)
        outs.append(out)
    return np.array(xs), outs, st


def test_servo_centres_the_aorta():
    xs, outs, _ = _servo_loop(aorta_x_mm=12.0)
    assert abs(xs[-1] - 12.0) < 0.5
    # the longitudinal step is constant while running
    assert np.allclose([float(o.longitudinal_mm) for o in outs], control.ServoConfig().step_mm)


def test_servo_ignores_a_bad_frame():
    xs, outs, _ = _servo_loop(aorta_x_mm=0.0, bad_frames=(10,), n=15)
    # a single frame with the mask 29 mm off-centre moves the probe by (almost) nothing
    assert np.abs(xs).max() < 0.1
    assert float(outs[10].centroid_offset_mm) < -20  # the raw centroid was bad


def test_servo_stops_after_k_empty_frames():
    cfg = control.ServoConfig()
    _, outs, st = _servo_loop(aorta_x_mm=0.0, n=30, empty_from=10)
    stopped = np.array([bool(o.stopped) for o in outs])
    assert not stopped[: 10 + cfg.stop_after - 1].any()
    assert stopped[10 + cfg.stop_after - 1 :].all()
    assert float(outs[-1].longitudinal_mm) == 0.0


def test_servo_inactive_frames_change_nothing():
    cfg = control.ServoConfig()
    st = control.servo_init(cfg)
    st2, out = jax.jit(control.servo_update)(
        cfg, st, jnp.zeros((H, W)), COL_MM, jnp.float32(0.0), jnp.bool_(False)
    )
    assert float(out.lateral_mm) == 0.0 and float(out.longitudinal_mm) == 0.0
    assert int(st2.missing) == 0 and not bool(st2.stopped)
