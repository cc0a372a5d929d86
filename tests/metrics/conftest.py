"""Analytic meshes for the metric tests: spheres and bulged tubes around known centrelines."""

import numpy as np
import pytest

from inrjax.types import Mesh


def tube_mesh(centre, tangent, radius, n_theta=64):
    """Closed tube: rings of ``radius [T]`` orthogonal to ``tangent [T, 3]`` around ``centre [T, 3]``,
    capped by fans to the end centres. Faces wind counter-clockwise seen from outside."""
    T = len(centre)
    t = tangent / np.linalg.norm(tangent, axis=1, keepdims=True)
    a = np.where(np.abs(t[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
    u = np.cross(t, a)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    w = np.cross(t, u)
    th = np.linspace(0, 2 * np.pi, n_theta, endpoint=False)
    ring = centre[:, None] + radius[:, None, None] * (
        np.cos(th)[None, :, None] * u[:, None] + np.sin(th)[None, :, None] * w[:, None])
    verts = np.concatenate([ring.reshape(-1, 3), centre[[0, -1]]])
    idx = np.arange(T * n_theta).reshape(T, n_theta)
    nxt = np.roll(idx, -1, axis=1)
    quads_a = np.stack([idx[:-1], nxt[:-1], nxt[1:]], -1).reshape(-1, 3)
    quads_b = np.stack([idx[:-1], nxt[1:], idx[1:]], -1).reshape(-1, 3)
    c0, c1 = T * n_theta, T * n_theta + 1
    cap0 = np.stack([np.full(n_theta, c0), nxt[0], idx[0]], -1)
    cap1 = np.stack([np.full(n_theta, c1), idx[-1], nxt[-1]], -1)
    faces = np.concatenate([quads_a, quads_b, cap0, cap1])
    m = Mesh(verts, faces.astype(np.int64))
    from inrjax.metrics.roughness import mesh_volume

    if mesh_volume(m) < 0:
        m = Mesh(verts, faces[:, ::-1].copy())
    return m


def bulge_radius(s, r0, bulge, s0, width):
    return r0 + bulge * np.exp(-0.5 * ((s - s0) / width) ** 2)


@pytest.fixture(scope="session")
def straight_bulged_tube():
    """Straight tube along y, R0 = 10 mm, a Gaussian bulge to 15 mm radius: max diameter 30 mm."""
    s = np.linspace(0, 120, 161)
    c = np.stack([np.zeros_like(s), s, np.full_like(s, -45.0)], -1)
    tang = np.tile([0.0, 1.0, 0.0], (len(s), 1))
    return tube_mesh(c, tang, bulge_radius(s, 10.0, 5.0, 60.0, 12.0)), 30.0


@pytest.fixture(scope="session")
def curved_bulged_tube():
    """Tube along a 90 degree arc of radius 70 mm, R0 = 8 mm bulging to 12 mm: max diameter 24 mm."""
    Rc = 70.0
    phi = np.linspace(0, np.pi / 2, 161)
    s = Rc * phi
    c = np.stack([Rc * np.cos(phi), Rc * np.sin(phi), np.zeros_like(phi)], -1)
    tang = np.stack([-np.sin(phi), np.cos(phi), np.zeros_like(phi)], -1)
    return tube_mesh(c, tang, bulge_radius(s, 8.0, 4.0, s[-1] / 2, 10.0)), 24.0
