"""Phantom: sdf vs ground-truth mesh, tissue classes, presets, determinism, vmap."""

import pathlib

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import trimesh

from sim.anatomy import base
from sim.anatomy import phantom as ph
from sim.anatomy import phantom_sample as ps
from sim.anatomy import presets
from sim.anatomy.tissue import Tissue

REPO = pathlib.Path(__file__).resolve().parents[2]
# Jitted once: eager op-by-op dispatch of these small graphs costs more than compiling.
sample = jax.jit(ps.sample_volunteer, static_argnums=1)
tissue_at = jax.jit(lambda v, *a: v.tissue_at(*a))
aorta_sdf = jax.jit(lambda v, *a: v.aorta_sdf(*a))


@pytest.fixture(scope="module")
def v1():
    return presets.v1().build()[0]


@pytest.fixture(scope="module")
def mesh(v1):
    return v1.ground_truth_mesh(spacing_mm=1.0)


def test_mesh_watertight_and_on_zero_set(v1, mesh):
    tm = mesh.to_trimesh()
    assert tm.is_watertight
    assert tm.volume > 0  # faces outward
    pts, _ = trimesh.sample.sample_surface(tm, 3000, seed=0)
    sd = np.asarray(aorta_sdf(v1, pts))
    assert np.abs(sd).max() < 0.2


def test_true_max_diameter_matches_preset_and_mesh(v1, mesh):
    d = float(v1.true_max_diameter_mm())
    assert d == pytest.approx(50.0, abs=0.05)  # v1: 50 mm AAA
    y_an = float(v1.aneurysm[0])
    sl = mesh.vertices[np.abs(mesh.vertices[:, 1] - y_an) < 1.5]
    assert np.ptp(sl[:, 0]) == pytest.approx(d, abs=1.0)  # lateral width at the aneurysm peak


def test_tissue_classes_at_known_points(v1):
    nodes = np.asarray(v1.aorta_nodes)
    assert np.all(np.asarray(tissue_at(v1, nodes)) == Tissue.AORTA_LUMEN)
    # Just inside the outer wall, on the anterior side.
    wall = nodes[5] + np.array([0.0, 0.0, float(v1.aorta_radius[5]) - 0.5 * float(v1.wall_mm)])
    assert int(tissue_at(v1, wall)) == Tissue.AORTA_WALL
    x, y = 30.0, 20.0
    z = float(v1.skin_z(x, y))
    assert int(tissue_at(v1, [x, y, z + 1.0])) == Tissue.OUTSIDE
    assert int(tissue_at(v1, [x, y, z - 0.5])) == Tissue.SKIN
    assert int(tissue_at(v1, [x, y, z - float(v1.layers[0]) - 2.0])) == Tissue.FAT
    # Vertebral body centre: 1 semi-axis behind the anterior surface at a body's mid-height.
    yb = float(v1.vertebra_centres_y()[4])
    zb = float(ph.spine_front_z(v1.spine, v1.belly, yb)) - float(v1.spine[5])
    assert int(tissue_at(v1, [0.0, yb, zb])) == Tissue.BONE
    yd = yb + 0.5 * float(v1.spine[6])  # half a period on: the disc
    zd = float(ph.spine_front_z(v1.spine, v1.belly, yd)) - float(v1.spine[5])
    assert int(tissue_at(v1, [0.0, yd, zd])) == Tissue.DISC
    # IVC: to the patient's right (-x) of the aorta.
    ivc = v1.ivc
    zi = float(ph.spine_front_z(v1.spine, v1.belly, 0.0)) + float(ivc[3]) + float(ivc[1])
    assert float(ivc[0]) < float(nodes[:, 0].min())
    assert int(tissue_at(v1, [float(ivc[0]), 0.0, zi])) == Tissue.IVC


def test_skin_near_zero_and_body_below(v1):
    assert float(v1.skin_z(0.0, 0.0)) == pytest.approx(0.0, abs=1e-6)
    assert float(v1.skin_z(80.0, 40.0)) < 0.0
    assert np.all(np.asarray(v1.aorta_nodes)[:, 2] < -30.0)


def test_start_end_and_centreline(v1):
    start, end = v1.aorta_start_end()
    assert float(start[1]) > float(end[1])  # cranial (head = +y) first
    c = np.asarray(v1.aorta_centreline(50))
    np.testing.assert_allclose(c[0], start, atol=1e-4)
    np.testing.assert_allclose(c[-1], end, atol=1e-3)
    step = np.linalg.norm(np.diff(c, axis=0), axis=1)
    assert np.ptp(step) < 0.05 * step.mean() + 1e-3  # equal arc-length spacing
    assert np.all(np.asarray(aorta_sdf(v1, c)) < 0)


def test_same_seed_same_bits_and_seeds_differ():
    cfg = ps.VolunteerConfig()
    f = sample
    a = f(jax.random.PRNGKey(7), cfg)
    b = f(jax.random.PRNGKey(7), cfg)
    c = f(jax.random.PRNGKey(8), cfg)
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    assert not np.array_equal(np.asarray(a.aorta_nodes), np.asarray(c.aorta_nodes))


def _queries(vol, pts):
    return vol.aorta_sdf(pts), vol.tissue_at(pts)


def test_vmap_over_4_volunteers_equals_4_calls():
    cfg = ps.VolunteerConfig()
    keys = jax.random.split(jax.random.PRNGKey(3), 4)
    vols = jax.vmap(ps.sample_volunteer, in_axes=(0, None))(keys, cfg)
    pts = jax.random.uniform(jax.random.PRNGKey(0), (4, 200, 3), minval=-90.0, maxval=60.0)
    sd, tis = jax.jit(jax.vmap(_queries))(vols, pts)
    one = jax.jit(_queries)
    for i in range(4):
        vi = ps.sample_volunteer(keys[i], cfg)
        np.testing.assert_allclose(np.asarray(vols.aorta_nodes[i]), np.asarray(vi.aorta_nodes), rtol=1e-6, atol=1e-5)
        sdi, tii = one(vi, pts[i])
        np.testing.assert_allclose(np.asarray(sd[i]), np.asarray(sdi), atol=1e-4)
        np.testing.assert_array_equal(np.asarray(tis[i]), np.asarray(tii))


def test_presets_differ_have_aneurysms_and_match_yaml():
    p1, p2 = presets.v1(), presets.v2()
    (a, ba), (b, bb) = p1.build(), p2.build()
    assert float(a.true_max_diameter_mm()) > 30 and float(b.true_max_diameter_mm()) > 30
    assert float(a.true_max_diameter_mm()) != pytest.approx(float(b.true_max_diameter_mm()), abs=1.0)
    assert float(ba.period_s) != pytest.approx(float(bb.period_s))
    for p in (p1, p2):
        assert presets.load_preset(REPO / "configs" / "volunteer" / f"{p.name}.yaml") == p
    r = presets.load_preset(REPO / "configs" / "volunteer" / "random.yaml")
    assert r.anatomy == ps.VolunteerConfig() and r.name == "random"


def test_no_bifurcation_and_no_aneurysm_switches():
    cfg = ps.VolunteerConfig(bifurcation=False, aneurysm_prob=0.0, aorta_radius_mm=(10.0, 10.0),
                             aorta_taper=(1.0, 1.0))
    v = sample(jax.random.PRNGKey(0), cfg)
    assert float(v.true_max_diameter_mm()) == pytest.approx(20.0, abs=1e-4)
    il_end = v.iliac_nodes[:, -1]
    assert np.all(np.asarray(aorta_sdf(v, il_end)) > 0)  # iliacs switched off


@pytest.mark.parametrize("n_segments", [4, 12, 32])
def test_sdf_over_the_segments_nearest_a_plane_is_exact_below_its_margin(v1, n_segments):
    # tilted planes through the aneurysm, the neck and the bifurcation; in-plane points on a
    # 100 mm x 100 mm grid. Too few segments must show up as a small margin, never as a
    # wrong sdf below it.
    u, w = np.meshgrid(np.linspace(-50, 50, 81), np.linspace(-50, 50, 81))
    for frac, tilt in ((0.5, 0.0), (0.2, 0.3), (0.97, -0.25)):
        c = v1.aorta_centreline(101)[int(frac * 100)]
        normal = np.array([0.0, np.cos(tilt), np.sin(tilt)], np.float32)  # about the aorta's axis (y)
        e1, e2 = np.array([1.0, 0.0, 0.0]), np.cross(normal, [1.0, 0.0, 0.0])
        pts = jnp.asarray(np.asarray(c) + u[..., None] * e1 + w[..., None] * e2, jnp.float32)
        truth = np.asarray(aorta_sdf(v1, pts))
        sd, margin = jax.jit((lambda v, *a: v.aorta_sdf_in_plane(*a)), static_argnums=4)(v1, pts, c, jnp.asarray(normal), n_segments)
        sd, margin = np.asarray(sd), float(margin)
        below = truth < margin - 5.0
        np.testing.assert_allclose(sd[below], truth[below], atol=1e-4)  # float rounding of another fusion
        assert (sd >= truth - 1e-4).all()  # fewer segments: never nearer
        if n_segments == 32:
            assert margin >= base.SDF_EXACT_BELOW_MM and (truth < 0).any() and below[truth < 1.0].all()
        if n_segments == 4:
            assert margin < base.SDF_EXACT_BELOW_MM  # a 50 mm aneurysm needs more than 4
    # all segments: the plain sdf and no margin
    sd, margin = v1.aorta_sdf_in_plane(pts, c, jnp.asarray(normal), 0)
    np.testing.assert_allclose(np.asarray(sd), truth, atol=1e-4)
    assert np.isinf(float(margin))
