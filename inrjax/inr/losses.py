"""Loss of the paper (Sec. II-C): L = L_i (MSE) + lambda L_s (cross-entropy).

Written per point; the batch loss averages with masks so padded or
out-of-fan pixels, and slices that failed QC (semantic weight 0), drop out.
"""

from __future__ import annotations

import jax.numpy as jnp
import optax

# Floor on mask sums so an all-masked batch gives a zero loss, not 0/0.
_MIN_COUNT = 1.0


def point_losses(intensity_pred, logits, intensity_true, label_true):
    """Per-point ``(squared error, cross-entropy)`` for ``[B]`` predictions and ``[B, M]`` logits."""
    se = (intensity_pred - intensity_true) ** 2
    ce = optax.softmax_cross_entropy_with_integer_labels(logits, label_true)
    return se, ce


def masked_loss(
    intensity_pred: jnp.ndarray,
    logits: jnp.ndarray,
    intensity_true: jnp.ndarray,
    label_true: jnp.ndarray,
    pixel_weight: jnp.ndarray,
    semantic_weight: jnp.ndarray,
    semantic_lambda: jnp.ndarray | float = 1.0,
) -> tuple[jnp.ndarray, dict[str, jnp.ndarray]]:
    """Batch loss.

    Args:
      intensity_pred, intensity_true: ``[B]`` intensities.
      logits: ``[B, M]``; label_true: ``[B]`` int.
      pixel_weight: ``[B]`` 1 for real in-fan pixels, 0 for padding.
      semantic_weight: ``[B]`` the slice's QC weight (0 drops the label loss, keeps intensity).
      semantic_lambda: weight of L_s against L_i (paper: 1).
    Returns:
      ``(loss, {"mse", "ce"})``.
    """
    se, ce = point_losses(intensity_pred, logits, intensity_true, label_true)
    mse = jnp.sum(pixel_weight * se) / jnp.maximum(jnp.sum(pixel_weight), _MIN_COUNT)
    sw = pixel_weight * semantic_weight
    ce_mean = jnp.sum(sw * ce) / jnp.maximum(jnp.sum(sw), _MIN_COUNT)
    return mse + semantic_lambda * ce_mean, {"mse": mse, "ce": ce_mean}
