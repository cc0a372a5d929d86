"""Cohort fits sharded over the devices of one host (``jax.sharding``).

A cohort is ``vmap`` over a leading volunteer axis; each volunteer's fit is
independent, so sharding that axis over a 1-D device mesh ("volunteer") splits
the program with no communication. With one device everything is unchanged.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

AXIS = "volunteer"


def volunteer_mesh(devices=None) -> Mesh:
    """A 1-D mesh named ``volunteer`` over ``devices`` (default: all visible devices)."""
    devices = jax.devices() if devices is None else list(devices)
    return Mesh(np.array(devices), (AXIS,))


def padded_size(num_volunteers: int, mesh: Mesh) -> int:
    """Smallest multiple of the mesh size that holds ``num_volunteers``."""
    n = mesh.size
    return -(-num_volunteers // n) * n


def pad_volunteers(tree, size: int):
    """Pad every leaf's leading axis to ``size`` by repeating the last volunteer.

    The copies fit the same data again and are dropped by :func:`unpad_volunteers`;
    repeating (rather than zero-filling) keeps every padded fit well-posed.
    """

    def pad(x):
        k = size - x.shape[0]
        return x if k == 0 else jnp.concatenate([x, jnp.repeat(x[-1:], k, axis=0)])

    return jax.tree.map(pad, tree)


def unpad_volunteers(tree, num_volunteers: int):
    return jax.tree.map(lambda x: x[:num_volunteers], tree)


def shard_volunteers(tree, mesh: Mesh):
    """Place every leaf with its leading (volunteer) axis split over ``mesh``.

    Leaves go device-to-device where they already live on a device (no host round trip).
    """
    sharding = NamedSharding(mesh, PartitionSpec(AXIS))
    return jax.tree.map(lambda x: jax.device_put(x, sharding), tree)
