"""Split a sampling config into static shape fields and traced knobs (shared by phantom and
breathing): only the shape fields recompile; ranges and probabilities enter as arrays."""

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
