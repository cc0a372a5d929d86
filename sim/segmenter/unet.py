"""A small U-Net (Ronneberger et al. 2015) for B-mode aorta segmentation, in Flax linen.

``logits = apply(params, images [B, H, W]) -> [B, H, W, num_classes]`` (class 0 background,
1 aorta). Encoder: per level two 3x3 conv + GroupNorm + ReLU, then 2x2 max-pool; decoder:
2x2 transposed conv, concatenation with the encoder's skip, two 3x3 conv blocks; a 1x1 conv
head. Any ``H, W`` works: inputs are zero-padded to a multiple of
``stride * 2^(levels - 1)`` (zero is what lies outside the fan anyway) and the logits
cropped back.

``input_stride`` > 1 runs the U-Net on the ``stride x stride`` average-pooled image and
brings its finest features back to full resolution with a transposed conv, where one conv
block over them and the full-resolution image refines the boundary. Why: on XLA:CPU a
training step costs about the same per level at 8-16 channels, so the full-resolution
level of a plain U-Net is as expensive as all coarser ones together (measured on 2 cores,
batch 16, features 8-64: 1.3 s per step at 128 px, 0.29 s at 64 px); the stride-2 stem
keeps full-resolution boundaries at a fraction of that cost.

GroupNorm rather than BatchNorm: no running statistics, so the parameters are the whole
model state (one pytree to checkpoint, no train/eval switch inside the robot loop).
"""

from __future__ import annotations

import dataclasses

import flax.linen as nn
import jax
import jax.numpy as jnp


@dataclasses.dataclass(frozen=True)
class UNetConfig:
    """Static (shape-defining) settings.

    Attributes:
      features: channels per level, finest first; ``len(features)`` levels (the last is
        the bottleneck), so the coarsest feature map is ``H / 2^(len - 1)``.
      num_classes: output classes including background.
      groups: GroupNorm groups (clipped to the channel count).
      input_stride: average-pool the image by this factor before the U-Net (1: plain U-Net).
      refine_features: channels of the full-resolution refinement block (``input_stride > 1``).
    """

    features: tuple[int, ...] = (8, 16, 32, 64)
    num_classes: int = 2
    groups: int = 4
    input_stride: int = 1
    refine_features: int = 8

    @property
    def multiple(self) -> int:
        """Input sizes are padded to a multiple of this, px."""
        return self.input_stride * 2 ** (len(self.features) - 1)

    @classmethod
    def from_dict(cls, d: dict) -> "UNetConfig":
        d = dict(d)
        if "features" in d:
            d["features"] = tuple(int(f) for f in d["features"])
        return cls(**d)


class ConvBlock(nn.Module):
    """Two (3x3 conv -> GroupNorm -> ReLU), ``[B, H, W, C] -> [B, H, W, features]``."""

    features: int
    groups: int

    @nn.compact
    def __call__(self, x: jax.Array) -> jax.Array:
        for _ in range(2):
            x = nn.Conv(self.features, (3, 3), padding="SAME")(x)
            x = nn.GroupNorm(num_groups=min(self.groups, self.features))(x)
            x = nn.relu(x)
        return x


class UNet(nn.Module):
    """``[B, H, W, 1]`` image (H, W multiples of ``config.multiple``) -> ``[B, H, W, K]`` logits."""

    config: UNetConfig

    @nn.compact
    def __call__(self, image: jax.Array) -> jax.Array:
        c = self.config
        s = c.input_stride
        x = nn.avg_pool(image, (s, s), strides=(s, s)) if s > 1 else image
        skips = []
        for f in c.features[:-1]:
            x = ConvBlock(f, c.groups)(x)
            skips.append(x)
            x = nn.max_pool(x, (2, 2), strides=(2, 2))
        x = ConvBlock(c.features[-1], c.groups)(x)
        for f, skip in zip(reversed(c.features[:-1]), reversed(skips)):
            x = nn.ConvTranspose(f, (2, 2), strides=(2, 2))(x)
            x = ConvBlock(f, c.groups)(jnp.concatenate([x, skip], -1))
        if s > 1:
            x = nn.ConvTranspose(c.refine_features, (s, s), strides=(s, s))(x)
            x = nn.Conv(c.refine_features, (3, 3), padding="SAME")(jnp.concatenate([x, image], -1))
            x = nn.relu(nn.GroupNorm(num_groups=min(c.groups, c.refine_features))(x))
        return nn.Conv(c.num_classes, (1, 1))(x)


def _pad_to(images: jax.Array, multiple: int) -> tuple[jax.Array, tuple[int, int]]:
    H, W = images.shape[-2:]
    ph, pw = (-H) % multiple, (-W) % multiple
    return jnp.pad(images, ((0, 0), (0, ph), (0, pw))), (H, W)


def make_unet(config: UNetConfig):
    """``(init(key) -> params, apply(params, images [B, H, W]) -> logits [B, H, W, K])``.

    ``images`` are B-mode frames in [0, 1] (0 outside the fan); ``apply`` is pure and
    jit/vmap-safe, and accepts any ``H, W``.
    """
    module = UNet(config)
    multiple = config.multiple

    def init(key: jax.Array, size_px: tuple[int, int] = (32, 32)):
        return module.init(key, jnp.zeros((1, *size_px, 1), jnp.float32))["params"]

    def apply(params, images: jax.Array) -> jax.Array:
        x, (H, W) = _pad_to(jnp.asarray(images, jnp.float32), multiple)
        logits = module.apply({"params": params}, x[..., None] - 0.5)  # centre [0, 1] on 0
        return logits[:, :H, :W]

    return init, apply


def num_params(params) -> int:
    return sum(int(x.size) for x in jax.tree_util.tree_leaves(params))
