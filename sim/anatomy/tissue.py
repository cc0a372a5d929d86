"""Tissue classes and the depth layers every volunteer kind shares (patient frame, mm)."""

from __future__ import annotations

import enum

import jax
import jax.numpy as jnp

# A distance standing for "far outside" where a structure is switched off (mm).
FAR_MM = 1.0e3


class Tissue(enum.IntEnum):
    """Tissue classes returned by the volunteers' ``tissue_at`` (priority: later entries win overlaps)."""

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
