"""Parametric abdominal phantom of a volunteer: skin, wall layers, aorta (+ aneurysm,
iliac bifurcation), IVC, vertebrae, psoas, bowel gas; fast JAX point queries.

Patient frame (mm): ``x`` lateral (patient's left = +x), ``y`` craniocaudal (head = +y),
``z`` anteroposterior, up (anterior = +z). The skin top at rest is near ``z = 0``
(``skin_z(0, belly_y0) = 0``) and the body lies below it (``z < 0``).

Anatomy (all at rest, i.e. at exhale):
  - skin surface ``z = skin_z(x, y)`` (a dome), then skin, subcutaneous fat and the muscle
    layer measured along -z below it; below them the viscera (generic soft tissue);
  - the lumbar spine: vertebral bodies (bone, elliptic cross-section) separated by discs,
    anterior surface at ``spine_depth`` below the midline skin, with a lordotic bulge;
    the psoas muscles either side;
  - the abdominal aorta from the hiatus (cranial, ``aorta_nodes[0]``) to the bifurcation
    (caudal, ``aorta_nodes[-1]``), its posterior wall resting on the spine, a radius
    profile tapering caudally plus an optional fusiform aneurysm (raised-cosine bulge,
    growing anteriorly), and optionally both common iliac arteries;
  - the IVC to the patient's right (-x): a flattened elliptic tube, dark like the aorta;
  - bowel-gas spheres in the viscera (bright, shadowing).

The aorta surface is the zero set of :func:`aorta_sdf`, a union of round cones between
consecutive centreline nodes (exact distance for each cone) smoothly joined to the iliacs.
:func:`ground_truth_mesh` is marching cubes of that same function, so they agree to the
meshing error. Label 1 in images is ``aorta_sdf < 0`` (wall included: the outer wall is
the boundary a segmentation traces and the one AAA diameters are measured on).

A volunteer from a CT label map (:class:`sim.labelmap.LabelMapVolunteer`, built by
:mod:`sim.labelmap_load`) answers the same queries: ``aorta_sdf``, ``classify``,
``tissue_at``, ``skin_z``, ``true_max_diameter_mm`` and ``ground_truth_mesh`` dispatch on
the pytree's type; ``echo_texture``, ``aorta_centreline`` and ``aorta_start_end`` read
fields both types share.
"""

from __future__ import annotations

import dataclasses
import enum
import pathlib

import flax.struct
import jax
import jax.numpy as jnp
import numpy as np

from inrjax.types import Mesh
from sim import breathing as breathing_lib
from sim import knobs as knobs_lib

Range = tuple[float, float]

# A distance standing for "far outside" where a structure is switched off (mm).
FAR_MM = 1.0e3


class Tissue(enum.IntEnum):
    """Tissue classes returned by :func:`tissue_at` (priority: later entries win overlaps)."""

    OUTSIDE = 0
    SKIN = 1
    FAT = 2
    MUSCLE = 3
    VISCERA = 4
    AORTA_WALL = 5
    AORTA_LUMEN = 6
    IVC = 7
    BONE = 8
    DISC = 9
    GAS = 10


NUM_TISSUES = len(Tissue)


@dataclasses.dataclass(frozen=True)
class VolunteerConfig:
    """Static shape fields and sampling ranges ``(lo, hi)`` (uniform) of a volunteer, mm.

    Shape fields: ``n_nodes`` aorta centreline nodes, ``n_iliac_nodes`` per iliac,
    ``bifurcation`` (iliacs on/off), ``n_gas`` gas spheres, ``n_texture`` texture waves.
    Probabilities ``aneurysm_prob``, ``gas_prob`` are per volunteer / per gas sphere.
    ``aneurysm_centre_frac`` is the aneurysm centre's position along the aorta, 0 at the
    bifurcation, 1 at the hiatus. ``belly_curv_*`` are skin dome curvatures (1/mm):
    ``skin_z = -cx x^2 - cy (y - y0)^2``. ``gas_depth_mm`` is below the muscle layer.
    """

    n_nodes: int = 64
    n_iliac_nodes: int = 6
    bifurcation: bool = True
    n_gas: int = 3
    n_texture: int = 6
    aorta_length_mm: Range = (130.0, 160.0)
    aorta_radius_mm: Range = (8.5, 11.0)
    aorta_taper: Range = (0.8, 0.9)
    aorta_x_mm: Range = (4.0, 12.0)
    sway_mm: Range = (0.0, 5.0)
    sway_wavelength_mm: Range = (150.0, 300.0)
    wall_mm: Range = (1.5, 2.5)
    aneurysm_prob: float = 0.5
    aneurysm_max_diameter_mm: Range = (35.0, 60.0)
    aneurysm_length_mm: Range = (50.0, 90.0)
    aneurysm_centre_frac: Range = (0.25, 0.45)
    iliac_radius_mm: Range = (5.0, 6.5)
    iliac_length_mm: Range = (35.0, 50.0)
    iliac_angle_deg: Range = (20.0, 32.0)
    ivc_offset_mm: Range = (24.0, 32.0)
    ivc_semi_lat_mm: Range = (9.0, 13.0)
    ivc_semi_ap_mm: Range = (5.0, 8.0)
    spine_depth_mm: Range = (72.0, 88.0)
    lordosis_mm: Range = (0.0, 8.0)
    aorta_gap_mm: Range = (1.0, 3.0)
    vertebra_height_mm: Range = (24.0, 30.0)
    disc_mm: Range = (7.0, 10.0)
    vertebra_semi_lat_mm: Range = (20.0, 25.0)
    vertebra_semi_ap_mm: Range = (14.0, 18.0)
    vertebra_phase: Range = (0.0, 1.0)
    skin_mm: Range = (1.5, 2.5)
    fat_mm: Range = (8.0, 25.0)
    muscle_mm: Range = (7.0, 12.0)
    belly_curv_x: Range = (0.0015, 0.003)
    belly_curv_y: Range = (0.0002, 0.0006)
    gas_prob: float = 0.5
    gas_radius_mm: Range = (5.0, 10.0)
    gas_abs_x_mm: Range = (35.0, 80.0)
    gas_depth_mm: Range = (5.0, 20.0)
    texture_amp: Range = (0.2, 0.35)

    @classmethod
    def from_dict(cls, d: dict) -> "VolunteerConfig":
        """Build from plain YAML keys; a scalar for a range field means ``(v, v)``."""
        return cls(**{k: breathing_lib._as_field(cls, k, v) for k, v in d.items()})


@flax.struct.dataclass
class Volunteer:
    """One volunteer's anatomy at rest, a pytree of arrays (mm unless noted).

    Attributes:
      aorta_nodes: ``[N, 3]`` centreline, cranial (hiatus) first, bifurcation last.
      aorta_radius: ``[N]`` outer-wall radius at each node.
      wall_mm: ``[]`` wall thickness (inside the radius).
      iliac_nodes: ``[2, M, 3]`` right (-x) and left iliac centrelines from the bifurcation.
      iliac_radius: ``[2, M]``; ``has_iliac`` ``[]`` 1.0 / 0.0.
      aneurysm: ``[3]`` (centre y, max diameter, length), diameter 0 when absent.
      ivc: ``[6]`` (x, z offset above spine, semi-lateral, semi-AP, y_min, y_max).
      spine: ``[8]`` (x, depth below midline skin, lordosis, lordosis centre y,
        semi-lateral, semi-AP, period, body height); ``vertebra_y0`` ``[]`` a body's top y.
      layers: ``[3]`` (skin, fat, muscle) thickness.
      belly: ``[3]`` (curv_x, curv_y, y0).
      gas_centre: ``[G, 3]``; gas_radius: ``[G]`` (< 0 when absent).
      tex_freq: ``[T, 3]`` rad/mm; tex_phase: ``[T]`` rad; texture_amp: ``[]``.
    """

    aorta_nodes: jax.Array
    aorta_radius: jax.Array
    wall_mm: jax.Array
    iliac_nodes: jax.Array
    iliac_radius: jax.Array
    has_iliac: jax.Array
    aneurysm: jax.Array
    ivc: jax.Array
    spine: jax.Array
    vertebra_y0: jax.Array
    layers: jax.Array
    belly: jax.Array
    gas_centre: jax.Array
    gas_radius: jax.Array
    tex_freq: jax.Array
    tex_phase: jax.Array
    texture_amp: jax.Array


# ----------------------------------------------------------------------------- sampling


def _skin_z(belly, x, y):
    return -belly[0] * x**2 - belly[1] * (y - belly[2]) ** 2


def _spine_front_z(spine, belly, y):
    """z of the vertebral bodies' anterior surface at craniocaudal position ``y``."""
    x_s, depth, lordosis, y_l = spine[0], spine[1], spine[2], spine[3]
    bulge = lordosis * jnp.exp(-0.5 * ((y - y_l) / 60.0) ** 2)  # 60 mm: lumbar curve scale
    return _skin_z(belly, x_s, y) - depth + bulge


_SHAPE_FIELDS = ("n_nodes", "n_iliac_nodes", "bifurcation", "n_gas", "n_texture")


def sample_volunteer(key: jax.Array, cfg: VolunteerConfig) -> Volunteer:
    """Draw a volunteer. Pure; ``jit``/``vmap`` over ``key``.

    Only the shape fields of ``cfg`` are static: its ranges and probabilities enter the
    compiled program as arrays, so presets with equal shapes share one compilation.
    """
    knobs, shape = knobs_lib.split(cfg, _SHAPE_FIELDS)
    return _sample_jit(key, knobs, shape)


def _sample(key: jax.Array, knobs: dict, shape: tuple) -> Volunteer:
    cfg = knobs_lib.join(knobs, _SHAPE_FIELDS, shape)
    N, M, G, T = cfg.n_nodes, cfg.n_iliac_nodes, cfg.n_gas, cfg.n_texture
    ks = jax.random.split(key, 4)
    # One draw per array (few PRNG kernels: compiles in a fraction of the time of one per field).
    u_all = jax.random.uniform(ks[0], (40,))
    u_gas = jax.random.uniform(ks[1], (6, G))
    u_tex = jax.random.uniform(ks[2], (2, T))
    n_tex = jax.random.normal(ks[3], (T, 3))
    idx = iter(range(40))

    def U(rng: Range):
        return rng[0] + (rng[1] - rng[0]) * u_all[next(idx)]

    L = U(cfg.aorta_length_mm)
    r0 = U(cfg.aorta_radius_mm)
    taper = U(cfg.aorta_taper)
    ax = U(cfg.aorta_x_mm)
    sway = U(cfg.sway_mm)
    lam = U(cfg.sway_wavelength_mm)
    sway_phase = U((0.0, 2 * np.pi))
    wall = U(cfg.wall_mm)
    has_an = U((0.0, 1.0)) < cfg.aneurysm_prob
    an_d = U(cfg.aneurysm_max_diameter_mm)
    an_len = U(cfg.aneurysm_length_mm)
    an_frac = U(cfg.aneurysm_centre_frac)
    layers = jnp.stack([U(cfg.skin_mm), U(cfg.fat_mm), U(cfg.muscle_mm)])
    belly = jnp.stack([U(cfg.belly_curv_x), U(cfg.belly_curv_y), jnp.float32(0.0)])
    gap = U(cfg.aorta_gap_mm)

    y = jnp.linspace(L / 2, -L / 2, N)  # cranial first
    s = (L / 2 - y) / L  # 0 at the hiatus, 1 at the bifurcation
    r_base = r0 * (1.0 - (1.0 - taper) * s)
    y_an = -L / 2 + an_frac * L
    u = (y - y_an) / (0.5 * an_len)
    bump = jnp.where(jnp.abs(u) < 1.0, 0.5 * (1.0 + jnp.cos(jnp.pi * u)), 0.0)
    r_peak = r0 * (1.0 - (1.0 - taper) * (L / 2 - y_an) / L)
    an_r = jnp.where(has_an, jnp.maximum(0.5 * an_d - r_peak, 0.0), 0.0)
    radius = r_base + an_r * bump
    an_d_true = jnp.where(has_an, 2.0 * jnp.max(radius), 0.0)

    # The spine sits deep enough that the largest aorta stays below the wall layers.
    min_depth = layers.sum() + gap + 2.0 * jnp.max(radius) + 8.0  # 8 mm of viscera above it
    depth = jnp.maximum(U(cfg.spine_depth_mm), min_depth)
    v_height = U(cfg.vertebra_height_mm)
    period = v_height + U(cfg.disc_mm)
    spine = jnp.stack([
        jnp.float32(0.0), depth, U(cfg.lordosis_mm), U((-30.0, 10.0)),
        U(cfg.vertebra_semi_lat_mm), U(cfg.vertebra_semi_ap_mm), period, v_height,
    ])
    vertebra_y0 = U(cfg.vertebra_phase) * spine[6]

    x = ax + sway * jnp.sin(2 * np.pi * y / lam + sway_phase)
    z = _spine_front_z(spine, belly, y) + gap + radius
    nodes = jnp.stack([x, y, z], -1)

    # Iliacs: from the bifurcation, diverging laterally, running caudally and slightly back.
    r_il = jnp.minimum(U(cfg.iliac_radius_mm), radius[-1])
    il_len = U(cfg.iliac_length_mm)
    ang = jnp.deg2rad(U(cfg.iliac_angle_deg))
    tt = jnp.linspace(0.0, 1.0, M)
    sides = jnp.array([-1.0, 1.0])
    dirs = jnp.stack([sides * jnp.sin(ang), -jnp.cos(ang) * jnp.ones(2), -0.25 * jnp.ones(2)], -1)
    dirs = dirs / jnp.linalg.norm(dirs, axis=-1, keepdims=True)
    il_nodes = nodes[-1] + il_len * tt[None, :, None] * dirs[:, None, :]
    il_radius = jnp.broadcast_to(r_il * (1.0 - 0.1 * tt), (2, M))

    ivc = jnp.stack([
        ax - U(cfg.ivc_offset_mm), jnp.float32(1.0), U(cfg.ivc_semi_lat_mm),
        U(cfg.ivc_semi_ap_mm), -L / 2 - 15.0, L / 2 + 20.0,
    ])

    def span(rng: Range, u):
        return rng[0] + (rng[1] - rng[0]) * u

    gx = span(cfg.gas_abs_x_mm, u_gas[0]) * jnp.where(u_gas[1] < 0.5, 1.0, -1.0)
    gy = (u_gas[2] - 0.5) * L
    gr = span(cfg.gas_radius_mm, u_gas[3])
    gz = _skin_z(belly, gx, gy) - layers.sum() - span(cfg.gas_depth_mm, u_gas[4]) - gr
    gas_radius = jnp.where(u_gas[5] < cfg.gas_prob, gr, -1.0)

    wavelength = span((4.0, 20.0), u_tex[0])  # mm: coarse echo-texture scale
    d = n_tex / jnp.linalg.norm(n_tex, axis=-1, keepdims=True)
    tex_freq = d * (2 * np.pi / wavelength)[:, None]
    return Volunteer(
        aorta_nodes=nodes, aorta_radius=radius, wall_mm=wall, iliac_nodes=il_nodes,
        iliac_radius=il_radius, has_iliac=jnp.float32(cfg.bifurcation),
        aneurysm=jnp.stack([y_an, an_d_true, jnp.where(has_an, an_len, 0.0)]), ivc=ivc,
        spine=spine, vertebra_y0=vertebra_y0, layers=layers, belly=belly, gas_centre=jnp.stack([gx, gy, gz], -1),
        gas_radius=gas_radius, tex_freq=tex_freq, tex_phase=span((0.0, 2 * np.pi), u_tex[1]),
        texture_amp=U(cfg.texture_amp),
    )


_sample_jit = jax.jit(_sample, static_argnums=2)


# ----------------------------------------------------------------------------- queries


def _round_cones(p, a, b, r1, r2):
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


def _tube_sdf(p, nodes, radius):
    """``[...]`` signed distance from ``p [..., 3]`` to the tube through ``nodes [N, 3]``."""
    d = _round_cones(jnp.asarray(p, jnp.float32), nodes[:-1], nodes[1:], radius[:-1], radius[1:])
    return jnp.min(d, 0)


def _smin(a, b, k):
    """Polynomial smooth minimum with blend width ``k`` mm (rounds the bifurcation crotch)."""
    h = jnp.maximum(k - jnp.abs(a - b), 0.0) / k
    return jnp.minimum(a, b) - h * h * k * 0.25


def _labelmap(vol):
    """:mod:`sim.labelmap` when ``vol`` is a :class:`sim.labelmap.LabelMapVolunteer` (a
    volunteer from a CT label map, same queries on grids), ``None`` for a parametric one."""
    if isinstance(vol, Volunteer):
        return None
    from sim import labelmap

    if not isinstance(vol, labelmap.LabelMapVolunteer):
        raise TypeError(f"not a volunteer: {type(vol).__name__}")
    return labelmap


# Images read the aorta sdf only below one sample step (< 0.4 mm: sign, wall depth, the
# along-ray slope at the wall). A culled sdf (:func:`aorta_sdf_in_plane`) is exact wherever
# the true one is below its margin less 5 mm (the 4 mm aorta-iliac blend dips 1 mm), so a
# frame is exact when its margin is at least this:
SDF_EXACT_BELOW_MM = 6.0


def aorta_sdf(vol: Volunteer, p_mm) -> jax.Array:
    """Signed distance (mm, < 0 inside) to the aorta's outer wall at rest points ``p [..., 3]``."""
    if (lm := _labelmap(vol)) is not None:
        return lm.aorta_sdf(vol, p_mm)
    p = jnp.asarray(p_mm, jnp.float32)
    return _aorta_and_iliacs(vol, p, _tube_sdf(p, vol.aorta_nodes, vol.aorta_radius))


def aorta_sdf_in_plane(vol: Volunteer, p_mm, plane_point, plane_normal, n_segments: int):
    """:func:`aorta_sdf` of points ``p [..., 3]`` that lie in one plane, over the
    ``n_segments`` aorta segments nearest that plane (the iliacs in full).

    The image plane crosses the aorta once; most of its 63 segments lie far off the plane
    and cannot be the nearest one of any in-plane point near the wall. A segment's round
    cone is at least ``key = dist(plane, axis segment) - max radius`` from every in-plane
    point, so keeping the ``n_segments`` smallest keys gives the exact tube distance wherever
    it is below the next key, the ``margin``, and the exact blended sdf wherever that is below
    ``margin - 5`` mm (:data:`SDF_EXACT_BELOW_MM`).

    Args:
      p_mm: ``[..., 3]`` rest-anatomy points, mm, all in the plane.
      plane_point, plane_normal: ``[3]`` a point of the plane and its unit normal.
      n_segments: segments kept (static); ``0`` or at least the aorta's: all (margin inf).
    Returns:
      ``(sdf [...] mm, margin [] mm)``.
    """
    idx, margin = segments_nearest_plane(vol, plane_point, plane_normal, n_segments)
    if idx is None:
        return aorta_sdf(vol, p_mm), margin
    nodes, radius = vol.aorta_nodes, vol.aorta_radius
    p = jnp.asarray(p_mm, jnp.float32)
    d = jnp.min(_round_cones(p, nodes[idx], nodes[idx + 1], radius[idx], radius[idx + 1]), 0)
    return _aorta_and_iliacs(vol, p, d), margin


def segments_nearest_plane(vol: Volunteer, plane_point, plane_normal, n_segments: int):
    """``(idx [n_segments] int32, margin [] mm)``: the aorta segments :func:`aorta_sdf_in_plane`
    keeps for a plane and its margin; ``(None, inf)`` when it keeps them all (``n_segments``
    0 or at least the aorta's, or a label-map volunteer, whose sdf is a grid)."""
    if _labelmap(vol) is not None or n_segments <= 0 or n_segments >= vol.aorta_nodes.shape[0] - 1:
        return None, jnp.float32(jnp.inf)
    h = (vol.aorta_nodes - plane_point) @ plane_normal  # [N] signed node heights over the plane
    apart = jnp.minimum(jnp.abs(h[:-1]), jnp.abs(h[1:]))
    r = vol.aorta_radius
    key = jnp.where(h[:-1] * h[1:] <= 0.0, 0.0, apart) - jnp.maximum(r[:-1], r[1:])
    neg_keys, idx = jax.lax.top_k(-key, n_segments + 1)
    return idx[:n_segments], -neg_keys[n_segments]


def _aorta_and_iliacs(vol: Volunteer, p, d):
    """The aorta tube's sdf ``d [...]`` blended with the iliacs' at points ``p [..., 3]``."""
    il = _smin(_tube_sdf(p, vol.iliac_nodes[0], vol.iliac_radius[0]),
               _tube_sdf(p, vol.iliac_nodes[1], vol.iliac_radius[1]), 4.0)  # 4 mm: crotch rounding
    il = jnp.where(vol.has_iliac > 0, il, FAR_MM)
    return _smin(d, il, 4.0)  # 4 mm: smooth aorta-iliac junction


def _ellipse_sdf(dx, dz, a, b):
    """Approximate signed distance to an axis-aligned ellipse (exact on the axes), mm."""
    return (jnp.sqrt((dx / a) ** 2 + (dz / b) ** 2) - 1.0) * jnp.minimum(a, b)


def ivc_sdf(vol: Volunteer, p_mm) -> jax.Array:
    """Approximate signed distance (mm) to the IVC at rest points ``p [..., 3]``."""
    p = jnp.asarray(p_mm, jnp.float32)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    x0, dz0, a, b, y0, y1 = (vol.ivc[i] for i in range(6))
    zc = _spine_front_z(vol.spine, vol.belly, y) + b + dz0
    d = _ellipse_sdf(x - x0, z - zc, a, b)
    return jnp.maximum(d, jnp.abs(y - 0.5 * (y0 + y1)) - 0.5 * (y1 - y0))


def _spine_fields(vol: Volunteer, p):
    """``(column_sdf, in_body, psoas_sdf)`` at rest points ``p [..., 3]``."""
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    sp = vol.spine
    a, b = sp[4], sp[5]
    zc = _spine_front_z(sp, vol.belly, y) - b
    col = _ellipse_sdf(x - sp[0], z - zc, a, b)
    in_body = jnp.mod(y - vol.vertebra_y0, sp[6]) < sp[7]
    dxp = jnp.abs(x - sp[0]) - (a + 8.0)  # psoas centres 8 mm outside the bodies' sides
    psoas = _ellipse_sdf(dxp, z - (zc - 2.0), 14.0, 16.0)  # 14 x 16 mm semi-axes
    return col, in_body, psoas


def skin_z(vol: Volunteer, x_mm, y_mm) -> jax.Array:
    """Skin height z (mm) at rest above ``(x, y)``; broadcasts."""
    if (lm := _labelmap(vol)) is not None:
        return lm.skin_z(vol, x_mm, y_mm)
    return _skin_z(vol.belly, jnp.asarray(x_mm, jnp.float32), jnp.asarray(y_mm, jnp.float32))


def classify(vol: Volunteer, p_anatomy, depth_mm, aorta_sd=None) -> jax.Array:
    """Tissue class ``int32 [...]`` from rest anatomy points ``p [..., 3]`` and the depth
    below the (possibly moving or probe-conforming) skin ``depth_mm [...]`` (< 0: outside).

    The wall layers are a function of the depth alone; internal structures of the rest
    anatomy override them (aorta > vertebra > IVC > gas > psoas > layers).
    """
    if (lm := _labelmap(vol)) is not None:
        return lm.classify(vol, p_anatomy, depth_mm, aorta_sd)
    p = jnp.asarray(p_anatomy, jnp.float32)
    d = jnp.asarray(depth_mm, jnp.float32)
    c = wall_layers(vol.layers, d)
    col, in_body, psoas = _spine_fields(vol, p)
    c = jnp.where((c == Tissue.VISCERA) & (psoas < 0), Tissue.MUSCLE, c)
    gas = jnp.min(jnp.linalg.norm(p[..., None, :] - vol.gas_centre, axis=-1) - vol.gas_radius, -1)
    c = jnp.where((c == Tissue.VISCERA) & (gas < 0), Tissue.GAS, c)
    c = jnp.where(ivc_sdf(vol, p) < 0, Tissue.IVC, c)
    c = jnp.where(col < 0, jnp.where(in_body, Tissue.BONE, Tissue.DISC), c)
    sd = aorta_sdf(vol, p) if aorta_sd is None else aorta_sd
    return with_aorta_and_outside(c, sd, vol.wall_mm, d)


def wall_layers(layers, depth_mm) -> jax.Array:
    """Tissue ``[...]`` of the abdominal wall by depth below the skin (mm): skin, fat, muscle
    for ``layers = [t_skin, t_fat, t_muscle]`` mm, viscera below."""
    d = depth_mm
    t_skin, t_fat, t_mus = layers[0], layers[1], layers[2]
    return jnp.where(d < t_skin, Tissue.SKIN,
                     jnp.where(d < t_skin + t_fat, Tissue.FAT,
                               jnp.where(d < t_skin + t_fat + t_mus, Tissue.MUSCLE, Tissue.VISCERA)))


def with_aorta_and_outside(c, aorta_sd_mm, wall_mm, depth_mm) -> jax.Array:
    """``c`` with the aorta (wall, lumen from its signed distance) over everything and
    ``OUTSIDE`` above the skin (``depth_mm < 0``); ``int32``."""
    c = jnp.where(aorta_sd_mm < 0, jnp.where(aorta_sd_mm < -wall_mm, Tissue.AORTA_LUMEN, Tissue.AORTA_WALL), c)
    return jnp.where(depth_mm < 0, Tissue.OUTSIDE, c).astype(jnp.int32)


def tissue_at(vol: Volunteer, p_mm) -> jax.Array:
    """Tissue class ``int32 [...]`` (:class:`Tissue`) at rest points ``p [..., 3]`` mm."""
    p = jnp.asarray(p_mm, jnp.float32)
    return classify(vol, p, skin_z(vol, p[..., 0], p[..., 1]) - p[..., 2])


def echo_texture(vol: Volunteer, p_mm) -> jax.Array:
    """Tissue-fixed echogenicity factor ``[...]`` around 1 at rest points (moves with them)."""
    p = jnp.asarray(p_mm, jnp.float32)
    w = jnp.sin(p @ vol.tex_freq.T + vol.tex_phase)
    return 1.0 + vol.texture_amp * jnp.mean(w, -1) * 2.0


def aorta_centreline(vol: Volunteer, n: int) -> jax.Array:
    """``[n, 3]`` points along the aorta centreline, equally spaced in arc length, cranial first."""
    nodes = vol.aorta_nodes
    seg = jnp.linalg.norm(jnp.diff(nodes, axis=0), axis=-1)
    s = jnp.concatenate([jnp.zeros(1), jnp.cumsum(seg)])
    q = jnp.linspace(0.0, s[-1], n)
    return jnp.stack([jnp.interp(q, s, nodes[:, i]) for i in range(3)], -1)


def aorta_start_end(vol: Volunteer) -> tuple[jax.Array, jax.Array]:
    """``([3], [3])``: centreline points (rest, mm) where a sweep begins (cranial, at the
    hiatus) and ends (caudal, at the bifurcation). Place the probe on the skin above them:
    ``skin_z(vol, p[0], p[1])``."""
    return vol.aorta_nodes[0], vol.aorta_nodes[-1]


def vertebra_centres_y(vol: Volunteer, n: int = 8) -> jax.Array:
    """``[n]`` y of vertebral-body centres nearest ``y = 0`` (for tests and probes)."""
    period, height = vol.spine[6], vol.spine[7]
    k0 = jnp.floor(-vol.vertebra_y0 / period) - n // 2
    return vol.vertebra_y0 + (k0 + jnp.arange(n)) * period + 0.5 * height


def true_max_diameter_mm(vol: Volunteer) -> jax.Array:
    """``[]`` maximum outer-wall diameter of the aorta (iliacs excluded), mm."""
    if (lm := _labelmap(vol)) is not None:
        return lm.true_max_diameter_mm(vol)
    return 2.0 * jnp.max(vol.aorta_radius)


def ground_truth_mesh(vol: Volunteer, spacing_mm: float = 1.0, chunk: int = 32768) -> Mesh:
    """Watertight aorta (+ iliacs) surface: marching cubes of :func:`aorta_sdf` (host side).

    Args:
      vol: one (unbatched) volunteer.
      spacing_mm: grid spacing; vertices lie within ~spacing^2 / (8 r) of the zero set.
      chunk: points per compiled sdf call.
    Returns:
      :class:`inrjax.types.Mesh` in rest patient-frame mm, faces outward (CCW). A label-map
      volunteer is meshed on its own sdf grid (``spacing_mm`` and ``chunk`` unused).
    """
    if (lm := _labelmap(vol)) is not None:
        return lm.ground_truth_mesh(vol)
    import trimesh
    from skimage import measure

    pts = [np.asarray(vol.aorta_nodes), np.asarray(vol.iliac_nodes).reshape(-1, 3)]
    rad = [np.asarray(vol.aorta_radius), np.asarray(vol.iliac_radius).reshape(-1)]
    if float(vol.has_iliac) == 0:
        pts, rad = pts[:1], rad[:1]
    P, R = np.concatenate(pts), np.concatenate(rad)
    margin = 2.0 * spacing_mm + 1.0  # two voxels of outside all round, for closed surfaces
    lo = (P - R[:, None]).min(0) - margin
    hi = (P + R[:, None]).max(0) + margin
    shape = np.ceil((hi - lo) / spacing_mm).astype(int) + 1
    axes = [lo[i] + spacing_mm * np.arange(shape[i]) for i in range(3)]
    sdf_fn = _aorta_sdf_jit
    # Narrow band: a coarse pass (4 voxels) finds where the surface can be; the fine
    # grid is evaluated there only. The sdf is 1-Lipschitz (smooth unions keep it below
    # 1), so a coarse |sdf| above the coarse cell diagonal rules the whole cell out.
    step = 4
    cax = [a[::step] for a in axes]
    coarse = _eval_points(sdf_fn, vol, np.stack(np.meshgrid(*cax, indexing="ij"), -1).reshape(-1, 3), chunk)
    coarse = coarse.reshape([len(a) for a in cax])
    up = coarse
    for i in range(3):
        up = np.repeat(up, step, axis=i)
    up = up[: shape[0], : shape[1], : shape[2]]
    band = np.abs(up) < 2.0 * step * spacing_mm * np.sqrt(3.0)
    sdf = np.where(up > 0, FAR_MM, -FAR_MM).astype(np.float32)
    ii = np.nonzero(band)
    pts = np.stack([axes[i][ii[i]] for i in range(3)], -1)
    sdf[ii] = _eval_points(sdf_fn, vol, pts, chunk)
    verts, faces, _, _ = measure.marching_cubes(sdf, 0.0, spacing=(spacing_mm,) * 3)
    tm = trimesh.Trimesh(verts + lo, faces, process=True)
    if tm.volume < 0:
        tm.invert()
    return Mesh.from_trimesh(tm)


_aorta_sdf_jit = jax.jit(aorta_sdf)


def _eval_points(fn, vol: Volunteer, pts: np.ndarray, chunk: int) -> np.ndarray:
    """``aorta_sdf`` at host points ``[P, 3]`` in fixed-size chunks (one compilation)."""
    n = pts.shape[0]
    pts = np.concatenate([pts, np.zeros(((-n) % chunk, 3))]).astype(np.float32)
    out = [np.asarray(fn(vol, pts[i : i + chunk])) for i in range(0, pts.shape[0], chunk)]
    return np.concatenate(out)[:n]


def save_ground_truth_ply(vol: Volunteer, path: str | pathlib.Path, spacing_mm: float = 1.0) -> Mesh:
    """Write :func:`ground_truth_mesh` as PLY (mm) and return it."""
    mesh = ground_truth_mesh(vol, spacing_mm)
    mesh.to_trimesh().export(str(path))
    return mesh


# ----------------------------------------------------------------------------- presets


@dataclasses.dataclass(frozen=True)
class Preset:
    """A named volunteer: anatomy and breathing configs plus the seed that draws them."""

    name: str
    seed: int
    anatomy: VolunteerConfig
    breathing: breathing_lib.BreathingConfig

    def keys(self) -> tuple[jax.Array, jax.Array]:
        root = jax.random.PRNGKey(self.seed)
        return jax.random.fold_in(root, 0), jax.random.fold_in(root, 1)

    def build(self) -> tuple[Volunteer, breathing_lib.BreathingParams]:
        """``(Volunteer, BreathingParams)`` drawn from the seed."""
        ka, kb = self.keys()
        return sample_volunteer(ka, self.anatomy), breathing_lib.sample_breathing(kb, self.breathing)

    @classmethod
    def from_dict(cls, d: dict) -> "Preset":
        """From the plain keys of ``configs/volunteer/*.yaml``: name, seed, anatomy, breathing."""
        return cls(
            name=str(d.get("name", "custom")), seed=int(d.get("seed", 0)),
            anatomy=VolunteerConfig.from_dict(dict(d.get("anatomy") or {})),
            breathing=breathing_lib.BreathingConfig.from_dict(dict(d.get("breathing") or {})),
        )


def load_preset(path: str | pathlib.Path) -> Preset:
    """Read a ``configs/volunteer/*.yaml`` file (plain keys) into a :class:`Preset`."""
    import yaml

    with open(path) as f:
        return Preset.from_dict(yaml.safe_load(f))


V1_ANATOMY = dict(
    aorta_length_mm=150.0, aorta_radius_mm=10.0, aorta_taper=0.85, aorta_x_mm=8.0, sway_mm=3.0,
    wall_mm=2.0, aneurysm_prob=1.0, aneurysm_max_diameter_mm=50.0, aneurysm_length_mm=70.0,
    aneurysm_centre_frac=0.35, spine_depth_mm=82.0, fat_mm=14.0, muscle_mm=10.0, gas_prob=0.5,
)
V1_BREATHING = dict(period_s=4.0, amplitude_mm=8.0, n_exp=2.0, ap_fraction=0.6, cc_per_ap=0.8)
V2_ANATOMY = dict(
    aorta_length_mm=140.0, aorta_radius_mm=9.0, aorta_taper=0.8, aorta_x_mm=5.0, sway_mm=5.0,
    wall_mm=1.8, aneurysm_prob=1.0, aneurysm_max_diameter_mm=40.0, aneurysm_length_mm=55.0,
    aneurysm_centre_frac=0.3, spine_depth_mm=76.0, fat_mm=22.0, muscle_mm=8.0, gas_prob=0.7,
    belly_curv_x=0.0018, lordosis_mm=6.0,
)
V2_BREATHING = dict(period_s=3.5, amplitude_mm=11.0, n_exp=1.5, ap_fraction=0.45, cc_per_ap=0.6,
                    period_cv=0.15, amplitude_cv=0.2)


def v1() -> Preset:
    """Slim volunteer, 50 mm infrarenal AAA, calm breathing (4 s, 8 mm)."""
    return Preset.from_dict(dict(name="v1", seed=1, anatomy=V1_ANATOMY, breathing=V1_BREATHING))


def v2() -> Preset:
    """Heavier volunteer (thicker fat, shallower spine), 40 mm AAA, faster deeper breathing."""
    return Preset.from_dict(dict(name="v2", seed=2, anatomy=V2_ANATOMY, breathing=V2_BREATHING))


def random_preset(seed: int) -> Preset:
    """A volunteer drawn from the default ranges with ``seed``."""
    return Preset(name=f"random-{seed}", seed=int(seed), anatomy=VolunteerConfig(),
                  breathing=breathing_lib.BreathingConfig())
