"""Analytic label-probability volumes for the meshing tests (no INR involved)."""

import numpy as np
import pytest

from inrjax.mesh import LabelVolume

# Width of the sigmoid edge of the probability, mm: about one voxel, like a trained field.
EDGE_MM = 0.5


def _grid(extent_mm, spacing_mm, offset_mm):
    n = np.ceil(2 * np.asarray(extent_mm) / spacing_mm).astype(int) + 1
    origin = -np.asarray(extent_mm, float) + offset_mm
    axes = [origin[i] + spacing_mm * np.arange(n[i]) for i in range(3)]
    return origin, np.stack(np.meshgrid(*axes, indexing="ij"), -1)


def sphere_sdf(p, R, c=(0.0, 0.0, 0.0)):
    return np.linalg.norm(p - np.asarray(c), axis=-1) - R


def capsule_sdf(p, R, L):
    """Tube of radius R along world y, length L between the centres of its round caps."""
    q = p.copy()
    q[..., 1] = p[..., 1] - np.clip(p[..., 1], -L / 2, L / 2)
    return np.linalg.norm(q, axis=-1) - R


def volume_from_sdf(sdf, extent_mm, spacing_mm=0.5, offset_mm=(0.13, -0.07, 0.041), sweep_axis=1):
    """Probability ``sigmoid(-sdf / (EDGE_MM / 4))`` on a grid whose origin is not a round number."""
    origin, P = _grid(extent_mm, spacing_mm, np.asarray(offset_mm))
    prob = 1.0 / (1.0 + np.exp(sdf(P) * 4.0 / EDGE_MM))
    return LabelVolume(prob, origin, np.full(3, spacing_mm), sweep_axis)


@pytest.fixture(scope="session")
def sphere_case():
    R = 8.0
    return R, (lambda p: sphere_sdf(p, R)), volume_from_sdf(lambda p: sphere_sdf(p, R), [R + 3] * 3)


@pytest.fixture(scope="session")
def tube_case():
    R, L = 7.0, 24.0
    sdf = lambda p: capsule_sdf(p, R, L)  # noqa: E731
    return (R, L), sdf, volume_from_sdf(sdf, [R + 3, L / 2 + R + 3, R + 3])
