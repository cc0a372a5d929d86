"""The INR of the paper: positional encoding + SIREN trunk + two linear heads.

SIREN (Sitzmann et al. 2020): ``h = sin(omega0 (W x + b))``; first layer
``W ~ U(-1/n, 1/n)``, later layers ``W ~ U(-sqrt(6/n)/omega0, sqrt(6/n)/omega0)``
with ``n`` the fan-in, so activations stay distributed as arcsine through depth.
The model is written for ONE point and vmapped over points by the caller.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import math

import flax.linen as nn
import jax
import jax.numpy as jnp

from inrjax import settings
from inrjax.inr.encoding import encoded_dim, positional_encoding
from inrjax.inr.pose_refine import PoseRefineConfig


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    """Static (shape-defining) model settings.

    Attributes:
      num_freqs: L of the positional encoding (paper: 10); 0 = no sines.
      include_input: keep the raw coordinates in the encoding.
      depth: number of SIREN layers (paper: 6).
      width: hidden width (paper: 256).
      omega0: first-layer frequency (Sitzmann: 30).
      hidden_omega0: frequency of later layers (Sitzmann: 30).
      num_classes: M, label classes including background.
      pose_refine: per-frame SE(3) pose corrections learned with the field
        (:class:`~inrjax.inr.pose_refine.PoseRefineConfig`; off by default).
      dtype: compute dtype of the hidden layers and heads, ``"float32"`` (default) or
        ``"bfloat16"``. Parameters (the optimiser's master weights) stay float32 either way;
        with bfloat16 the matmul operands, their outputs ``z`` and the stored activations are
        bfloat16 (half the activation bytes), while the first layer, the product ``omega0 * z``,
        the sine and the loss are float32. ``z`` itself is rounded to bfloat16 by its matmul
        (relative error up to 2^-9), so a hidden sine's argument carries a phase error up to
        ``omega0 |z| 2^-9`` (0.06 rad where ``omega0 z`` is 30 rad). Not the cause of the paper
        preset's rising training loss: float32 rises alike (docs/bench-history.md, 2026-12-15, b97717b).
    """

    num_freqs: int = 10
    include_input: bool = True
    depth: int = 6
    width: int = 256
    omega0: float = 30.0
    hidden_omega0: float = 30.0
    num_classes: int = 2
    dtype: str = "float32"
    pose_refine: PoseRefineConfig = PoseRefineConfig()

    def __post_init__(self) -> None:
        if isinstance(self.pose_refine, dict):  # from a config file: refuse unknown keys by name
            known = {f.name for f in dataclasses.fields(PoseRefineConfig)}
            unknown = sorted(set(self.pose_refine) - known)
            if unknown:
                raise settings.SettingError(f"config: unknown key inr.pose_refine.{unknown[0]} (known: "
                                            f"{', '.join(sorted(known))})")
            object.__setattr__(self, "pose_refine", PoseRefineConfig(**self.pose_refine))
        settings.integer_at_least("inr.num_freqs", self.num_freqs, 0)
        settings.integer_at_least("inr.depth", self.depth, 1)
        settings.integer_at_least("inr.width", self.width, 1)
        settings.positive("inr.omega0", self.omega0)
        settings.positive("inr.hidden_omega0", self.hidden_omega0)
        settings.integer_at_least("num_classes", self.num_classes, 2)
        settings.one_of("inr.dtype", self.dtype, ("float32", "bfloat16"))


def _uniform(bound: float) -> Callable:
    def init(key, shape, dtype=jnp.float32):
        return jax.random.uniform(key, shape, dtype, -bound, bound)

    return init


class SineLayer(nn.Module):
    """``sin(omega0 (W x + b))`` with Sitzmann's initialisation."""

    features: int
    omega0: float
    is_first: bool
    dtype: str = "float32"

    @nn.compact
    def __call__(self, x: jnp.ndarray) -> jnp.ndarray:
        fan_in = x.shape[-1]
        bound = 1.0 / fan_in if self.is_first else math.sqrt(6.0 / fan_in) / self.omega0
        dense = nn.Dense(
            self.features, kernel_init=_uniform(float(bound)),
            bias_init=_uniform(1.0 / math.sqrt(fan_in)), dtype=jnp.dtype(self.dtype),
        )
        z = dense(x)
        # omega0 * z and the sine are float32 whatever the compute dtype (z arrives rounded to it).
        return jnp.sin(self.omega0 * z.astype(jnp.float32)).astype(z.dtype)


class Field(nn.Module):
    """Intensity and label field at one normalised point.

    ``__call__(p [3], freq_weights [L] or None) -> (intensity [], logits [M])``.
    """

    config: ModelConfig

    @nn.compact
    def __call__(self, p: jnp.ndarray, freq_weights: jnp.ndarray | None = None) -> tuple[jnp.ndarray, jnp.ndarray]:
        c = self.config
        h = positional_encoding(p, c.num_freqs, c.include_input, freq_weights)
        dt = jnp.dtype(c.dtype)
        for i in range(c.depth):
            # The first layer stays float32: its inputs are the encoding and omega0 * z is large.
            h = SineLayer(c.width, c.omega0 if i == 0 else c.hidden_omega0, is_first=i == 0,
                          dtype="float32" if i == 0 else c.dtype)(h)
        head_bound = math.sqrt(6.0 / c.width) / c.hidden_omega0
        intensity = nn.Dense(1, kernel_init=_uniform(head_bound), dtype=dt, name="intensity_head")(h)[0]
        logits = nn.Dense(c.num_classes, kernel_init=_uniform(head_bound), dtype=dt, name="label_head")(h)
        return intensity.astype(jnp.float32), logits.astype(jnp.float32)


def make_field(config: ModelConfig):
    """Return ``(init(key) -> params, apply(params, p [B, 3], freq_weights [L] = None) -> (intensity [B],
    logits [B, M]))``."""
    module = Field(config)

    def init(key: jax.Array):
        return module.init(key, jnp.zeros(3, jnp.float32))["params"]

    def apply(params, points: jnp.ndarray, freq_weights: jnp.ndarray | None = None):
        return jax.vmap(lambda p: module.apply({"params": params}, p, freq_weights))(points)

    return init, apply


def flops_per_point(config: ModelConfig) -> int:
    """Multiply-add FLOPs (x2) of one forward pass through the dense layers."""
    dims = [encoded_dim(config.num_freqs, config.include_input)] + [config.width] * config.depth
    dense = sum(2 * a * b for a, b in zip(dims[:-1], dims[1:]))
    return dense + 2 * config.width * (1 + config.num_classes)
