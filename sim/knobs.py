"""Sampling configs shared by the phantom and the breathing: split into static shape fields and
traced knobs (only the shape fields recompile; ranges and probabilities enter as arrays), and
read from YAML."""

from __future__ import annotations

import dataclasses
import types

import jax.numpy as jnp


def split(cfg, shape_fields: tuple[str, ...]) -> tuple[dict, tuple]:
    """``(knobs, shape)``: every non-shape field of the dataclass ``cfg`` as float32 arrays,
    and the shape fields' values (hashable, for ``static_argnums``)."""
    shape = tuple(getattr(cfg, f) for f in shape_fields)
    knobs = {f.name: jnp.asarray(getattr(cfg, f.name), jnp.float32)
             for f in dataclasses.fields(cfg) if f.name not in shape_fields}
    return knobs, shape


def join(knobs: dict, shape_fields: tuple[str, ...], shape: tuple) -> types.SimpleNamespace:
    """The config again, as attributes, inside the traced sampler."""
    return types.SimpleNamespace(**knobs, **dict(zip(shape_fields, shape)))


def as_field(cls, name: str, value):
    """Coerce a YAML value to the type of dataclass field ``name`` (ranges become tuples)."""
    default = next(f.default for f in dataclasses.fields(cls) if f.name == name)
    if isinstance(default, tuple):
        if isinstance(value, (int, float)):
            return (float(value), float(value))
        lo, hi = value
        return (float(lo), float(hi))
    return value
