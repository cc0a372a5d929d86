"""The non-rigid breathing model (issue 35): B-spline fields that reproduce linear motion, stay
bounded, start as the translation model, and its oracle maps by the simulator's truth."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from inrjax.breathing.state import breathing_state_mm
from inrjax.data.synthetic import default_geometry, tube_sweep
from inrjax.inr import deformation
from inrjax.inr import motion as motion_lib
from inrjax.inr.data import make_fit_data
from inrjax.inr.loop import run_fit
from inrjax.inr.motion_start import starting_motion
from inrjax.inr.siren import ModelConfig
from inrjax.inr.train import Hyper, TrainConfig, make_fit
from tests.inr.fit_checks import resume_is_exact, vmapped_seeds_equal_separate_fits

TINY = ModelConfig(num_freqs=3, depth=2, width=32)
TRAIN = TrainConfig(batch="pixels", batch_size=128, steps=40, steps_per_chunk=10)


def test_basis_is_a_partition_of_unity_and_reproduces_linear_fields():
    x = jnp.linspace(-1.2, 1.2, 101)
    for n in (4, 5, 7):
        b = deformation.bspline_basis(x, n)
        np.testing.assert_allclose(b.sum(-1), 1.0, atol=1e-6)
        assert float(b.min()) >= 0.0
        # a cubic B-spline's control j sits at t = j - 1 (its Greville abscissa): linear controls, linear field
        t_ctrl = np.arange(n) - 1.0
        x_ctrl = t_ctrl / (0.5 * (n - 3)) - 1.0
        inside = np.abs(np.asarray(x)) <= 1.0
        np.testing.assert_allclose(np.asarray(b @ jnp.asarray(0.3 * x_ctrl - 0.1))[inside],
                                   0.3 * np.asarray(x)[inside] - 0.1, atol=1e-6)


def test_field_is_bounded_and_a_pitch_is_represented():
    n = 5
    g = (np.arange(n) - 1.0) / 1.0 - 1.0  # control positions in [-1, 1] units for n = 5
    gy, gz = np.meshgrid(g, g, indexing="ij")
    coeffs = np.zeros((n, n, n, 3), np.float32)
    # a small rotation about x per mm of breathing: displacement (0, -0.02 z, 0.02 y)
    coeffs[..., 1] = -0.02 * gz[None]
    coeffs[..., 2] = 0.02 * gy[None]
    unit = jnp.asarray(np.random.default_rng(0).uniform(-1, 1, (64, 3)), jnp.float32)
    got = deformation.spline_field(jnp.asarray(coeffs), unit, bound=1.0)
    want = np.stack([np.zeros(64), -0.02 * unit[:, 2], 0.02 * unit[:, 1]], -1)
    np.testing.assert_allclose(got, want, atol=1e-5)  # tanh(x) = x to 1e-6 at 0.02
    huge = deformation.spline_field(jnp.full((n, n, n, 3), 50.0), unit, bound=0.5)
    assert float(jnp.max(jnp.abs(huge))) <= 0.5


def test_zero_fields_are_the_translation_model_and_fold_free():
    p = deformation.init_params(5, hysteresis=True)
    assert deformation.min_jacobian_det(p, 5.0, 4.0, 1.0, np.array([30.0, 40.0, 50.0])) == pytest.approx(1.0)
    m = {"w": jnp.array([0.0, -1.0, 0.5]), **p}
    unit = jnp.zeros((2, 3))
    np.testing.assert_array_equal(motion_lib.shift_mm(m, jnp.array([2.0, 2.0]), jnp.array([0, 1]), unit,
                                                      jnp.array([1.0, -1.0])), [[0.0, -2.0, 1.0]] * 2)
    assert float(deformation.regulariser(p, 1.0)) == 0.0
    with pytest.raises(ValueError, match="grid_points"):
        motion_lib.MotionConfig(grid_points=3)


def _sweep():
    sweep, _ = tube_sweep(num_frames=24, length_mm=36.0, geometry=default_geometry(16, 16), breathing_mm=5.0,
                          breathing_period_s=2.5, motion_w=(0.4, 0.0, 0.7), frame_rate_hz=4.0)
    s, _ = breathing_state_mm(sweep.trajectory, sweep.timestamps)
    return sweep, make_fit_data(sweep, breath_mm=s)


def test_nonrigid_fit_starts_as_the_translation_model_and_moves_its_fields():
    """Frozen fields (field lr = w's lr = 0, no residual): the same field as the translation model's;
    on, the fields move."""
    sweep, data = _sweep()
    nonrigid = motion_lib.MotionConfig(nonrigid=True)
    fit = make_fit(TINY, TRAIN, sweep.num_frames, sweep.image_shape, motion=nonrigid)
    rigid = make_fit(TINY, TRAIN, sweep.num_frames, sweep.image_shape, motion=motion_lib.MotionConfig())
    frozen = motion_lib.MotionConfig(nonrigid=True, lr_scale=0.0)
    a, _ = run_fit(rigid, data, jax.random.PRNGKey(1), Hyper.from_config(TRAIN, frozen), progress=False)
    b, _ = run_fit(fit, data, jax.random.PRNGKey(1), Hyper.from_config(TRAIN, frozen), progress=False)
    jax.tree.map(lambda x, y: np.testing.assert_array_equal(x, y), a.params["field"], b.params["field"])
    c, _ = run_fit(fit, data, jax.random.PRNGKey(1), Hyper.from_config(TRAIN, nonrigid), progress=False)
    assert float(jnp.abs(c.params["motion"]["A"]).max()) > 1e-4 and float(jnp.abs(c.params["motion"]["B"]).max()) > 1e-4


# the vmap and resume machinery is the same for every params tree (tested in the default suite on
# the translation model and the pose refinement); the non-rigid fields' own check is `slow`
@pytest.mark.slow
def test_nonrigid_fit_seeds_vmap_and_resume_exactly(tmp_path):
    sweep, data = _sweep()
    nonrigid = motion_lib.MotionConfig(nonrigid=True)
    fit = make_fit(TINY, TRAIN, sweep.num_frames, sweep.image_shape, motion=nonrigid)
    hyper = Hyper.from_config(TRAIN, nonrigid)
    singles = vmapped_seeds_equal_separate_fits(fit, data, hyper)
    resume_is_exact(fit, data, hyper, tmp_path, {"motion": repr(nonrigid)}, singles[0])


def test_oracle_maps_by_the_truth_and_learns_nothing():
    """``field_from_truth``: every point goes through the given true map at its frame's time; the
    motion params stay at zero and the field trains on the mapped points."""
    sweep, data = _sweep()
    cfg, _ = starting_motion(motion_lib.MotionConfig(field_from_truth=True, nonrigid=True), sweep, None, None)
    assert cfg.lr_scale == 0.0 and not cfg.residual and not cfg.nonrigid
    shift = jnp.asarray([0.0, 0.0, 2.0])

    def truth(p, t):  # a known map: 2 mm down, plus 0.1 mm per second
        return p - shift - 0.1 * t[:, None]

    fit = make_fit(TINY, TRAIN, sweep.num_frames, sweep.image_shape, motion=cfg, truth_map=truth)
    world = jnp.asarray(sweep.W_T_I[:3, :3, 3], jnp.float32)
    sid = jnp.arange(3)
    params = fit.init(jax.random.PRNGKey(0), data, Hyper.from_config(TRAIN, cfg)).params
    got = fit.corrections.to_canonical(params, data, world, sid)
    np.testing.assert_allclose(got, world - shift - 0.1 * data.time_s[:3, None], atol=1e-5)
    poses = fit.corrections.corrected_poses(params, data, sweep.W_T_I)
    np.testing.assert_allclose(poses[:, :3, 3] - sweep.W_T_I[:, :3, 3],
                               -np.asarray(shift)[None] - 0.1 * np.asarray(data.time_s)[:, None], atol=1e-4)
    with pytest.raises(ValueError, match="true breathing map"):
        make_fit(TINY, TRAIN, sweep.num_frames, sweep.image_shape, motion=cfg)


def test_fold_penalty_is_zero_for_gentle_fields_and_grows_past_the_margin():
    n, half = 5, jnp.asarray([40.0, 40.0, 40.0])  # control spacing 40 mm
    gentle = {"A": jnp.zeros((n, n, n, 3)).at[2, :, :, 2].set(0.5)}  # steps of 0.5 mm/mm over 40 mm
    assert float(deformation.fold_penalty(gentle, 5.0, 0.0, half)) == 0.0  # slope 5 * 0.5 / 40 < 0.5
    steep = {"A": jnp.zeros((n, n, n, 3)).at[2, :, :, 2].set(8.0)}  # slope 5 * 8 / 40 = 1.0 > 0.5
    assert float(deformation.fold_penalty(steep, 5.0, 0.0, half)) > 0.0


def test_the_model_class_represents_the_realistic_worlds_breathing():
    """Least squares over V1's abdomen through two breaths: the simulator's true non-rigid breathing
    (depth coupling, caudal falloff, craniocaudal lag, pitch) left over by the translation model
    (``s w + delta(t)``: any one translation per instant) is > 0.5 mm RMS; the non-rigid form
    (``+ s A(x) + r B(x)``, 5^3 cubic B-splines, driven by the skin's state and rate only) leaves
    under a tenth of it."""
    from sim import breathing as br
    from sim.anatomy import presets
    from sim.world import breathing_field as bf

    vol, breath = presets.v1().build()
    cfg = bf.NonRigidBreathingConfig()
    c = np.asarray(bf.mid_point(vol))
    skin = float(vol.skin_z(c[0], c[1]))
    lo, hi = np.array([c[0] - 30, c[1] - 45, skin - 110]), np.array([c[0] + 30, c[1] + 45, skin - 15])
    rng = np.random.default_rng(0)
    pts = lo + (hi - lo) * rng.uniform(size=(300, 3))
    starts = np.asarray(breath.starts_s)
    times = np.linspace(starts[1], starts[3], 32)
    unit = jnp.asarray(2 * (pts - lo) / (hi - lo) - 1, jnp.float32)
    basis = np.asarray(jnp.einsum("pi,pj,pk->pijk", *(deformation.bspline_basis(unit[:, k], 5) for k in range(3)))
                       ).reshape(len(pts), -1)  # [P, 125]
    rows, target = {"rigid": [], "nonrigid": []}, []
    for k, t in enumerate(times):
        true = np.asarray(jnp.asarray(pts, jnp.float32) - bf.rest_points(vol, breath, cfg, jnp.asarray(pts, jnp.float32), t))
        s = float(br.skin_offset_mm(breath, t))
        r = (float(br.skin_offset_mm(breath, t + 1e-2)) - float(br.skin_offset_mm(breath, t - 1e-2))) / 2e-2
        per_time = np.zeros((len(pts), len(times)))
        per_time[:, k] = 1.0  # delta(t): one translation per instant
        rows["rigid"].append(np.concatenate([s * np.ones((len(pts), 1)), per_time], 1))
        rows["nonrigid"].append(np.concatenate([s * basis, r * basis, per_time], 1))
        target.append(true)
    target = np.concatenate(target)  # [T P, 3]
    rms = {}
    for name, blocks in rows.items():
        X = np.concatenate(blocks)
        coef = np.linalg.lstsq(X, target, rcond=None)[0]
        rms[name] = float(np.sqrt(np.mean(np.sum((X @ coef - target) ** 2, -1))))
    assert rms["rigid"] > 0.5 and rms["nonrigid"] < 0.1 * rms["rigid"], rms  # measured 0.89 and 0.016 mm
