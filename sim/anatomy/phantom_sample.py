"""Draw a parametric volunteer (:class:`sim.anatomy.phantom.Volunteer`) from sampling ranges.

Patient frame and anatomy as in :mod:`sim.anatomy.phantom` (mm).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from sim import knobs as knobs_lib
from sim.anatomy.phantom import Volunteer, skin_height, spine_front_z

Range = tuple[float, float]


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
        return cls(**{k: knobs_lib.as_field(cls, k, v) for k, v in d.items()})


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
    z = spine_front_z(spine, belly, y) + gap + radius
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
    gz = skin_height(belly, gx, gy) - layers.sum() - span(cfg.gas_depth_mm, u_gas[4]) - gr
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
