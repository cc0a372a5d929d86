"""Parametric abdominal phantom of a volunteer: skin, wall layers, aorta (+ aneurysm,
iliac bifurcation), IVC, vertebrae, psoas, bowel gas; fast JAX point queries.

Patient frame (mm): ``x`` lateral (patient's left = +x), ``y`` craniocaudal (head = +y),
``z`` anteroposterior, up (anterior = +z). The skin top at rest is near ``z = 0``
(``skin_z(0, belly_y0) = 0``) and the body lies below it (``z < 0``).

Anatomy (all at rest, i.e. at exhale):
  - skin surface ``z = skin_z(x, y)`` (a dome), then skin, subcutaneous fat and the muscle
    layer measured along -z below it; below them the viscera (generic soft tissue);
  - the lumbar spine: vertebral bodies (bone, elliptic cross-section) separated by discs,
    anterior surface at ``spine_depth`` below the midline skin, with a lordotic bulge;
    the psoas muscles either side;
  - the abdominal aorta from the hiatus (cranial, ``aorta_nodes[0]``) to the bifurcation
    (caudal, ``aorta_nodes[-1]``), its posterior wall resting on the spine, a radius
    profile tapering caudally plus an optional fusiform aneurysm (raised-cosine bulge,
    growing anteriorly), and optionally both common iliac arteries;
  - the IVC to the patient's right (-x): a flattened elliptic tube, dark like the aorta;
  - bowel-gas spheres in the viscera (bright, shadowing).

The aorta surface is the zero set of :meth:`Volunteer.aorta_sdf`, a union of round cones between
consecutive centreline nodes (exact distance for each cone) smoothly joined to the iliacs.
:meth:`Volunteer.ground_truth_mesh` is marching cubes of that same function, so they agree to the
meshing error. Label 1 in images is ``aorta_sdf < 0`` (wall included: the outer wall is
the boundary a segmentation traces and the one AAA diameters are measured on).

The queries are methods of :class:`Volunteer` (the interface :class:`sim.anatomy.base.Anatomy`,
which a CT label-map volunteer implements too). Sampling: :mod:`sim.anatomy.phantom_sample`;
named volunteers: :mod:`sim.anatomy.presets`.
"""


from __future__ import annotations

import flax.struct
import jax
import jax.numpy as jnp

from inrjax.types import Mesh
from sim.anatomy.base import Anatomy
from sim.anatomy.sdf import ellipse_sdf, round_cones, smin, tube_sdf
from sim.anatomy.tissue import FAR_MM, Tissue, wall_layers, with_aorta_and_outside


def skin_height(belly, x, y):
    """Rest skin height z (mm) of the dome ``belly = [curv_x, curv_y, y0]`` at ``(x, y)``."""
    return -belly[0] * x**2 - belly[1] * (y - belly[2]) ** 2


def spine_front_z(spine, belly, y):
    """z of the vertebral bodies' anterior surface at craniocaudal position ``y`` (mm)."""
    x_s, depth, lordosis, y_l = spine[0], spine[1], spine[2], spine[3]
    bulge = lordosis * jnp.exp(-0.5 * ((y - y_l) / 60.0) ** 2)  # 60 mm: lumbar curve scale
    return skin_height(belly, x_s, y) - depth + bulge


@flax.struct.dataclass
class Volunteer(Anatomy):
    """One volunteer's anatomy at rest, a pytree of arrays (mm unless noted).

    Attributes:
      aorta_nodes: ``[N, 3]`` centreline, cranial (hiatus) first, bifurcation last.
      aorta_radius: ``[N]`` outer-wall radius at each node.
      wall_mm: ``[]`` wall thickness (inside the radius).
      iliac_nodes: ``[2, M, 3]`` right (-x) and left iliac centrelines from the bifurcation.
      iliac_radius: ``[2, M]``; ``has_iliac`` ``[]`` 1.0 / 0.0.
      aneurysm: ``[3]`` (centre y, max diameter, length), diameter 0 when absent.
      ivc: ``[6]`` (x, z offset above spine, semi-lateral, semi-AP, y_min, y_max).
      spine: ``[8]`` (x, depth below midline skin, lordosis, lordosis centre y,
        semi-lateral, semi-AP, period, body height); ``vertebra_y0`` ``[]`` a body's top y.
      layers: ``[3]`` (skin, fat, muscle) thickness.
      belly: ``[3]`` (curv_x, curv_y, y0).
      gas_centre: ``[G, 3]``; gas_radius: ``[G]`` (< 0 when absent).
      tex_freq: ``[T, 3]`` rad/mm; tex_phase: ``[T]`` rad; texture_amp: ``[]``.
    """

    aorta_nodes: jax.Array
    aorta_radius: jax.Array
    wall_mm: jax.Array
    iliac_nodes: jax.Array
    iliac_radius: jax.Array
    has_iliac: jax.Array
    aneurysm: jax.Array
    ivc: jax.Array
    spine: jax.Array
    vertebra_y0: jax.Array
    layers: jax.Array
    belly: jax.Array
    gas_centre: jax.Array
    gas_radius: jax.Array
    tex_freq: jax.Array
    tex_phase: jax.Array
    texture_amp: jax.Array

    def aorta_sdf(self, p_mm) -> jax.Array:
        """Signed distance (mm, < 0 inside) to the aorta's outer wall at rest points ``p [..., 3]``."""
        p = jnp.asarray(p_mm, jnp.float32)
        return self._aorta_and_iliacs(p, tube_sdf(p, self.aorta_nodes, self.aorta_radius))

    def aorta_sdf_in_plane(self, p_mm, plane_point, plane_normal, n_segments: int):
        """:meth:`aorta_sdf` of points ``p [..., 3]`` that lie in one plane, over the
        ``n_segments`` aorta segments nearest that plane (the iliacs in full).

        The image plane crosses the aorta once; most of its 63 segments lie far off the plane
        and cannot be the nearest one of any in-plane point near the wall. A segment's round
        cone is at least ``key = dist(plane, axis segment) - max radius`` from every in-plane
        point, so keeping the ``n_segments`` smallest keys gives the exact tube distance wherever
        it is below the next key, the ``margin``, and the exact blended sdf wherever that is below
        ``margin - 5`` mm (:data:`sim.anatomy.base.SDF_EXACT_BELOW_MM`).

        Args:
          p_mm: ``[..., 3]`` rest-anatomy points, mm, all in the plane.
          plane_point, plane_normal: ``[3]`` a point of the plane and its unit normal.
          n_segments: segments kept (static); ``0`` or at least the aorta's: all (margin inf).
        Returns:
          ``(sdf [...] mm, margin [] mm)``.
        """
        idx, margin = self.segments_nearest_plane(plane_point, plane_normal, n_segments)
        if idx is None:
            return self.aorta_sdf(p_mm), margin
        nodes, radius = self.aorta_nodes, self.aorta_radius
        p = jnp.asarray(p_mm, jnp.float32)
        d = jnp.min(round_cones(p, nodes[idx], nodes[idx + 1], radius[idx], radius[idx + 1]), 0)
        return self._aorta_and_iliacs(p, d), margin

    def segments_nearest_plane(self, plane_point, plane_normal, n_segments: int):
        """``(idx [n_segments] int32, margin [] mm)``: the aorta segments :meth:`aorta_sdf_in_plane`
        keeps for a plane and its margin; ``(None, inf)`` when it keeps them all (``n_segments``
        0 or at least the aorta's)."""
        if n_segments <= 0 or n_segments >= self.aorta_nodes.shape[0] - 1:
            return None, jnp.float32(jnp.inf)
        h = (self.aorta_nodes - plane_point) @ plane_normal  # [N] signed node heights over the plane
        apart = jnp.minimum(jnp.abs(h[:-1]), jnp.abs(h[1:]))
        r = self.aorta_radius
        key = jnp.where(h[:-1] * h[1:] <= 0.0, 0.0, apart) - jnp.maximum(r[:-1], r[1:])
        neg_keys, idx = jax.lax.top_k(-key, n_segments + 1)
        return idx[:n_segments], -neg_keys[n_segments]

    def _aorta_and_iliacs(self, p, d):
        """The aorta tube's sdf ``d [...]`` blended with the iliacs' at points ``p [..., 3]``."""
        il = smin(tube_sdf(p, self.iliac_nodes[0], self.iliac_radius[0]),
                  tube_sdf(p, self.iliac_nodes[1], self.iliac_radius[1]), 4.0)  # 4 mm: crotch rounding
        il = jnp.where(self.has_iliac > 0, il, FAR_MM)
        return smin(d, il, 4.0)  # 4 mm: smooth aorta-iliac junction

    def ivc_sdf(self, p_mm) -> jax.Array:
        """Approximate signed distance (mm) to the IVC at rest points ``p [..., 3]``."""
        p = jnp.asarray(p_mm, jnp.float32)
        x, y, z = p[..., 0], p[..., 1], p[..., 2]
        x0, dz0, a, b, y0, y1 = (self.ivc[i] for i in range(6))
        zc = spine_front_z(self.spine, self.belly, y) + b + dz0
        d = ellipse_sdf(x - x0, z - zc, a, b)
        return jnp.maximum(d, jnp.abs(y - 0.5 * (y0 + y1)) - 0.5 * (y1 - y0))

    def _spine_fields(self, p):
        """``(column_sdf, in_body, psoas_sdf)`` at rest points ``p [..., 3]``."""
        x, y, z = p[..., 0], p[..., 1], p[..., 2]
        sp = self.spine
        a, b = sp[4], sp[5]
        zc = spine_front_z(sp, self.belly, y) - b
        col = ellipse_sdf(x - sp[0], z - zc, a, b)
        in_body = jnp.mod(y - self.vertebra_y0, sp[6]) < sp[7]
        dxp = jnp.abs(x - sp[0]) - (a + 8.0)  # psoas centres 8 mm outside the bodies' sides
        psoas = ellipse_sdf(dxp, z - (zc - 2.0), 14.0, 16.0)  # 14 x 16 mm semi-axes
        return col, in_body, psoas

    def skin_z(self, x_mm, y_mm) -> jax.Array:
        """Skin height z (mm) at rest above ``(x, y)``; broadcasts."""
        return skin_height(self.belly, jnp.asarray(x_mm, jnp.float32), jnp.asarray(y_mm, jnp.float32))

    def classify(self, p_anatomy, depth_mm, aorta_sd=None) -> jax.Array:
        """Tissue class ``int32 [...]`` from rest anatomy points ``p [..., 3]`` and the depth
        below the (possibly moving or probe-conforming) skin ``depth_mm [...]`` (< 0: outside).

        The wall layers are a function of the depth alone; internal structures of the rest
        anatomy override them (aorta > vertebra > IVC > gas > psoas > layers).
        """
        p = jnp.asarray(p_anatomy, jnp.float32)
        d = jnp.asarray(depth_mm, jnp.float32)
        c = wall_layers(self.layers, d)
        col, in_body, psoas = self._spine_fields(p)
        c = jnp.where((c == Tissue.VISCERA) & (psoas < 0), Tissue.MUSCLE, c)
        gas = jnp.min(jnp.linalg.norm(p[..., None, :] - self.gas_centre, axis=-1) - self.gas_radius, -1)
        c = jnp.where((c == Tissue.VISCERA) & (gas < 0), Tissue.GAS, c)
        c = jnp.where(self.ivc_sdf(p) < 0, Tissue.IVC, c)
        c = jnp.where(col < 0, jnp.where(in_body, Tissue.BONE, Tissue.DISC), c)
        sd = self.aorta_sdf(p) if aorta_sd is None else aorta_sd
        return with_aorta_and_outside(c, sd, self.wall_mm, d)

    def vertebra_centres_y(self, n: int = 8) -> jax.Array:
        """``[n]`` y of vertebral-body centres nearest ``y = 0`` (for tests and probes)."""
        period, height = self.spine[6], self.spine[7]
        k0 = jnp.floor(-self.vertebra_y0 / period) - n // 2
        return self.vertebra_y0 + (k0 + jnp.arange(n)) * period + 0.5 * height

    def true_max_diameter_mm(self) -> jax.Array:
        """``[]`` maximum outer-wall diameter of the aorta (iliacs excluded), mm."""
        return 2.0 * jnp.max(self.aorta_radius)

    def ground_truth_mesh(self, spacing_mm: float = 1.0, chunk: int = 32768) -> Mesh:
        """Watertight aorta (+ iliacs) surface: :func:`sim.anatomy.phantom_mesh.sdf_mesh`
        (marching cubes of :meth:`aorta_sdf`, host side; one unbatched volunteer).

        Args:
          spacing_mm: grid spacing; vertices lie within ~spacing^2 / (8 r) of the zero set.
          chunk: points per compiled sdf call.
        Returns:
          :class:`inrjax.types.Mesh` in rest patient-frame mm, faces outward (CCW).
        """
        from sim.anatomy.phantom_mesh import sdf_mesh

        return sdf_mesh(self, spacing_mm, chunk)
