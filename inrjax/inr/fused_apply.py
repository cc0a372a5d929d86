"""The SIREN field's ``apply`` with its hidden layers in the fused Pallas kernel
(:func:`inrjax.inr.fused_siren.sine_dense`); benchmarked in ``bench/fit_fused.py``, not wired
into training."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from inrjax.inr.encoding import positional_encoding
from inrjax.inr.fused_siren import pad_rows, padded_rows, sine_dense
from inrjax.inr.siren import ModelConfig


def make_fused_apply(config: ModelConfig, *, block_rows: int = 128, block_k: int = 64, num_warps: int = 8,
                     num_stages: int = 2, interpret: bool | None = None):
    """``apply(params, points [B, 3]) -> (intensity [B], logits [B, M])``: ``make_field(config)[1]``
    on the same params, batched, with the hidden layers (1 .. depth-1) in :func:`sine_dense`.

    The encoding (per point, vmapped), the float32 first layer and the heads are jnp with the
    Flax path's dtypes. The batch is padded once to a multiple of ``block_rows`` (zero points)
    and the heads' outputs sliced back, so the hidden layers never pad or slice; padded points'
    outputs are dropped, so they get zero cotangents and add nothing to any gradient.
    """
    c = config
    dt = jnp.dtype(c.dtype)
    tiling = dict(block_rows=block_rows, block_k=block_k, num_warps=num_warps, num_stages=num_stages,
                  interpret=interpret)

    def apply(params, points: jnp.ndarray):
        b = points.shape[0]
        pts = pad_rows(points, padded_rows(b, block_rows))
        h = jax.vmap(lambda p: positional_encoding(p, c.num_freqs, c.include_input))(pts)
        first = params["SineLayer_0"]["Dense_0"]
        h = jnp.sin(c.omega0 * (jnp.dot(h, first["kernel"]) + first["bias"]))  # float32, as Flax's layer 0
        for i in range(1, c.depth):
            layer = params[f"SineLayer_{i}"]["Dense_0"]
            h = sine_dense(h.astype(dt), layer["kernel"], layer["bias"], c.hidden_omega0, **tiling)

        def head(name):
            p = params[name]
            return (jnp.dot(h.astype(dt), p["kernel"].astype(dt)) + p["bias"].astype(dt)).astype(jnp.float32)[:b]

        return head("intensity_head")[:, 0], head("label_head")

    return apply
