"""Positional encoding gamma(p) of NeRF, as the paper uses it (Sec. II-C).

gamma(p) = (p, sin(2^0 pi p), cos(2^0 pi p), ..., sin(2^(L-1) pi p), cos(2^(L-1) pi p)),
per axis, for points ``p`` normalised to [-1, 1]^3.
"""

from __future__ import annotations

import jax.numpy as jnp


def encoded_dim(num_freqs: int, include_input: bool = True, in_dim: int = 3) -> int:
    """Output width of :func:`positional_encoding`: ``in_dim * (2 L + include_input)``."""
    return in_dim * (2 * num_freqs + int(include_input))


def positional_encoding(p: jnp.ndarray, num_freqs: int, include_input: bool = True,
                        freq_weights: jnp.ndarray | None = None) -> jnp.ndarray:
    """Encode one point.

    Args:
      p: ``[3]`` point in [-1, 1]^3.
      num_freqs: L; 0 with ``include_input`` is the identity.
      include_input: keep ``p`` itself in front of the sines and cosines.
      freq_weights: optional ``[L]`` weight of each frequency's sines and cosines (BARF's
        coarse-to-fine schedule, :func:`inrjax.inr.pose_refine.frequency_weights`).
    Returns:
      ``[encoded_dim(L)]``; the sines of all axes for frequency k, then the cosines.
    """
    parts = [p] if include_input else []
    if num_freqs > 0:
        freqs = (2.0 ** jnp.arange(num_freqs)) * jnp.pi  # [L]
        angles = (freqs[:, None] * p[None, :]).reshape(-1)  # [L*3], frequency-major
        if freq_weights is None:
            parts += [jnp.sin(angles), jnp.cos(angles)]
        else:
            wk = jnp.repeat(freq_weights, p.shape[0])
            parts += [wk * jnp.sin(angles), wk * jnp.cos(angles)]
    if not parts:
        raise ValueError("positional_encoding: num_freqs=0 with include_input=False encodes nothing")
    return jnp.concatenate(parts)
