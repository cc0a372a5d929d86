"""One step's loss and gradient as the sum over ``k`` micro-batches (``train.micro_batches``).

The paper's loss of a batch ``B`` is ``L = sum_B pw se / sum_B pw + lambda sum_B pw sw ce / sum_B pw sw``
(:func:`inrjax.inr.losses.masked_loss`). Its denominators depend on the batch's weights only, not on the
parameters, so ``L`` and its gradient are exact sums over any split of ``B``: each micro-batch adds its
numerators over the whole batch's denominators. Computed as a ``lax.scan`` over ``k`` micro-batches of
``B / k`` points, each layer's activations are ``1 / k`` the size and can stay in the GPU's L2 cache
between a matmul and its sine; the optimiser still takes one step per batch (the paper's schedule), and
the loss equals the one-batch loss to float rounding (the order of the sums changes).
"""

from __future__ import annotations

from typing import Callable

import jax
import jax.numpy as jnp

# Floor on the weight sums, as masked_loss's, so an all-masked batch gives a zero loss.
_MIN_COUNT = 1.0


def _split(x: jnp.ndarray, k: int) -> jnp.ndarray:
    """``[B, ...]`` -> ``[k, ceil(B / k), ...]``, zero-padded (padding carries weight 0)."""
    b = x.shape[0]
    m = -(-b // k)
    pad = jnp.zeros((m * k - b,) + x.shape[1:], x.dtype)
    return jnp.concatenate([x, pad]).reshape((k, m) + x.shape[1:])


def value_and_grad(point_losses: Callable, params, batch: tuple, k: int, semantic_lambda) -> tuple:
    """``((loss, {"mse", "ce"}), grads)`` of the batch loss, summed over ``k`` micro-batches.

    Args:
      point_losses: ``(params, world [b, 3], sid [b], intensity [b], label [b]) -> (se [b], ce [b])``.
      params: the parameters (any pytree).
      batch: ``(world [B, 3], sid [B], intensity [B], label [B], pixel_weight [B], semantic_weight [B])``.
      k: the number of micro-batches (``B`` need not divide: the last is padded with weight 0).
      semantic_lambda: the label term's weight.
    """
    world, sid, it, lt, pw, sw = batch
    n_pw = jnp.maximum(jnp.sum(pw), _MIN_COUNT)
    n_sw = jnp.maximum(jnp.sum(pw * sw), _MIN_COUNT)

    def part(p, mb):
        w_, s_, i_, l_, pw_, sw_ = mb
        se, ce = point_losses(p, w_, s_, i_, l_)
        mse, ce_mean = jnp.sum(pw_ * se) / n_pw, jnp.sum(pw_ * sw_ * ce) / n_sw
        return mse + semantic_lambda * ce_mean, (mse, ce_mean)

    def body(acc, mb):
        (loss, (mse, ce)), g = jax.value_and_grad(part, has_aux=True)(params, mb)
        return jax.tree.map(jnp.add, acc, (loss, mse, ce, g)), None

    zeros = (jnp.zeros(()), jnp.zeros(()), jnp.zeros(()), jax.tree.map(jnp.zeros_like, params))
    (loss, mse, ce, grads), _ = jax.lax.scan(body, zeros, tuple(_split(x, k) for x in batch))
    return (loss, {"mse": mse, "ce": ce}), grads
