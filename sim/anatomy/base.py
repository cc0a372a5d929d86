"""The interface every volunteer kind implements, and the queries built on it.

Patient frame (mm): ``x`` lateral (patient's left = +x), ``y`` craniocaudal (head = +y),
``z`` anteroposterior, up (anterior = +z); the skin top at rest is near ``z = 0``. All
queries take rest-anatomy points (the callers move points back to rest with
:mod:`sim.breathing` before they query).

Kinds: :class:`sim.anatomy.phantom.Volunteer` (parametric) and
:class:`sim.anatomy.labelmap.LabelMapVolunteer` (a CT label map). Both are pytrees (jit,
vmap) and subclass :class:`Anatomy`: they implement ``aorta_sdf``, ``skin_z``,
``classify``, ``true_max_diameter_mm`` and ``ground_truth_mesh`` (and the parametric one
the plane-culled sdf); the rest here reads fields both carry: ``aorta_nodes [N, 3]``
(centreline, cranial first) and the echo texture ``tex_freq [T, 3]`` rad/mm,
``tex_phase [T]`` rad, ``texture_amp []``.
"""

from __future__ import annotations

import pathlib

import jax
import jax.numpy as jnp
import numpy as np

from inrjax.types import Mesh

# Images read the aorta sdf only below one sample step (< 0.4 mm: sign, wall depth, the
# along-ray slope at the wall). A culled sdf (:meth:`Anatomy.aorta_sdf_in_plane`) is exact
# wherever the true one is below its margin less 5 mm (the 4 mm aorta-iliac blend dips 1 mm),
# so a frame is exact when its margin is at least this:
SDF_EXACT_BELOW_MM = 6.0


class Anatomy:
    """A volunteer's rest anatomy (a pytree of arrays, mm): the queries of the simulator."""

    # ------------------------------------------------------------------ implemented per kind

    def aorta_sdf(self, p_mm) -> jax.Array:
        """Signed distance (mm, < 0 inside) to the aorta's outer wall at rest points ``p [..., 3]``."""
        raise NotImplementedError

    def skin_z(self, x_mm, y_mm) -> jax.Array:
        """Skin height z (mm) at rest above ``(x, y)``; broadcasts."""
        raise NotImplementedError

    def classify(self, p_anatomy, depth_mm, aorta_sd=None) -> jax.Array:
        """Tissue class ``int32 [...]`` (:class:`sim.anatomy.tissue.Tissue`) from rest points
        ``p [..., 3]`` and the depth below the (moving or probe-conforming) skin
        ``depth_mm [...]`` (< 0: outside); ``aorta_sd [...]``: the aorta sdf there if known."""
        raise NotImplementedError

    def true_max_diameter_mm(self) -> jax.Array:
        """``[]`` maximum outer-wall diameter of the aorta (iliacs excluded), mm."""
        raise NotImplementedError

    def ground_truth_mesh(self, spacing_mm: float = 1.0, chunk: int = 32768) -> Mesh:
        """Watertight aorta surface at rest (patient mm, faces outward; host side)."""
        raise NotImplementedError

    def segments_nearest_plane(self, plane_point, plane_normal, n_segments: int):
        """``(idx [n_segments] int32, margin [] mm)``: the aorta segments
        :meth:`aorta_sdf_in_plane` keeps for a plane and its margin; ``(None, inf)`` when it
        keeps them all (here: always; a kind whose sdf is not a grid may cull)."""
        return None, jnp.float32(jnp.inf)

    def aorta_sdf_in_plane(self, p_mm, plane_point, plane_normal, n_segments: int):
        """:meth:`aorta_sdf` of points ``p [..., 3]`` that lie in one plane (``plane_point``,
        unit ``plane_normal`` ``[3]``), over the ``n_segments`` aorta segments nearest it:
        ``(sdf [...] mm, margin [] mm)``, exact wherever the sdf is below ``margin - 5`` mm.
        Here the full sdf with an infinite margin."""
        return self.aorta_sdf(p_mm), self.segments_nearest_plane(plane_point, plane_normal, n_segments)[1]

    # ------------------------------------------------------------------ shared

    def tissue_at(self, p_mm) -> jax.Array:
        """Tissue class ``int32 [...]`` at rest points ``p [..., 3]`` mm (depth below the rest skin)."""
        p = jnp.asarray(p_mm, jnp.float32)
        return self.classify(p, self.skin_z(p[..., 0], p[..., 1]) - p[..., 2])

    def echo_texture(self, p_mm) -> jax.Array:
        """Tissue-fixed echogenicity factor ``[...]`` around 1 at rest points (moves with them)."""
        p = jnp.asarray(p_mm, jnp.float32)
        w = jnp.sin(p @ self.tex_freq.T + self.tex_phase)
        return 1.0 + self.texture_amp * jnp.mean(w, -1) * 2.0

    def aorta_centreline(self, n: int) -> jax.Array:
        """``[n, 3]`` points along the aorta centreline, equally spaced in arc length, cranial first."""
        nodes = self.aorta_nodes
        seg = jnp.linalg.norm(jnp.diff(nodes, axis=0), axis=-1)
        s = jnp.concatenate([jnp.zeros(1), jnp.cumsum(seg)])
        q = jnp.linspace(0.0, s[-1], n)
        return jnp.stack([jnp.interp(q, s, nodes[:, i]) for i in range(3)], -1)

    def aorta_start_end(self) -> tuple[jax.Array, jax.Array]:
        """``([3], [3])``: centreline points (rest, mm) where a sweep begins (cranial, at the
        hiatus) and ends (caudal, at the bifurcation). Place the probe on the skin above them:
        ``vol.skin_z(p[0], p[1])``."""
        return self.aorta_nodes[0], self.aorta_nodes[-1]

    def save_ground_truth_ply(self, path: str | pathlib.Path, spacing_mm: float = 1.0) -> Mesh:
        """Write :meth:`ground_truth_mesh` as PLY (mm) and return it."""
        mesh = self.ground_truth_mesh(spacing_mm)
        mesh.to_trimesh().export(str(path))
        return mesh


@jax.jit
def _aorta_sdf_jit(vol: Anatomy, p_mm) -> jax.Array:
    return vol.aorta_sdf(p_mm)


def aorta_sdf_host(vol: Anatomy, pts: np.ndarray, chunk: int) -> np.ndarray:
    """``vol.aorta_sdf`` at host points ``[P, 3]`` mm -> ``[P]`` mm, in fixed-size compiled
    chunks of ``chunk`` points (one compilation)."""
    n = pts.shape[0]
    pts = np.concatenate([pts, np.zeros(((-n) % chunk, 3))]).astype(np.float32)
    out = [np.asarray(_aorta_sdf_jit(vol, pts[i : i + chunk])) for i in range(0, pts.shape[0], chunk)]
    return np.concatenate(out)[:n]
