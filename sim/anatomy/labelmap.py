"""A volunteer built from a CT label map: the volunteer interface (:class:`sim.anatomy.base.Anatomy`) on grids.

Patient frame and rest anatomy as in :mod:`sim.anatomy.phantom` (mm; ``x`` patient's left, ``y``
head, ``z`` anterior; skin top over the aorta's mid-level near ``z = 0``). Three fields,
all computed once on the host by :func:`sim.anatomy.labelmap_load.load_volunteer` and sampled here
in JAX (so the jitted B-mode simulator and robot loop take this pytree unchanged):

  - tissue classes: the label map itself, one :class:`~sim.anatomy.tissue.Tissue` per voxel
    (labels mapped by a table), looked up at the nearest voxel through the map's affine.
    Generic soft tissue (the body label, unlisted labels, unlabelled voxels) takes the wall
    layers (skin, fat, muscle) by depth below the skin, exactly as the parametric phantom;
    points above the skin are outside;
  - the aorta: a signed distance (mm, < 0 inside) on a fine axis-aligned grid, sampled
    trilinearly, so it is continuous and not voxel-stepped;
  - the skin: a rest height map ``z(x, y)``, sampled bilinearly.

The breathing motion (:mod:`sim.breathing`) applies to it the same way as to the
parametric volunteer: the callers move points back to rest before they query.
"""

from __future__ import annotations

import flax.struct
import jax
import jax.numpy as jnp
import numpy as np
from jax.scipy.ndimage import map_coordinates

from inrjax.types import Mesh
from sim.anatomy.base import Anatomy
from sim.anatomy.tissue import Tissue, wall_layers, with_aorta_and_outside


@flax.struct.dataclass
class LabelMapVolunteer(Anatomy):
    """One volunteer's anatomy at rest from a label map, a pytree of arrays (mm unless noted).

    Attributes:
      tissue: ``[I, J, K]`` uint8 :class:`Tissue` per voxel of the map (``VISCERA`` for
        generic soft tissue; the aorta's voxels too, as the aorta comes from ``sdf``).
      voxel_T_patient: ``[4, 4]`` patient mm -> voxel index of ``tissue``.
      patient_T_ras: ``[4, 4]`` the map's world (NIfTI RAS+, scanner mm) -> patient mm.
      sdf: ``[X, Y, Z]`` signed distance to the aorta's outer wall on an axis-aligned grid.
      sdf_origin: ``[3]`` patient position of ``sdf[0, 0, 0]``; sdf_spacing: ``[]`` grid step.
      skin: ``[Sx, Sy]`` rest skin height z; skin_origin ``[2]`` (x, y) of ``skin[0, 0]``;
        skin_spacing ``[]``.
      aorta_nodes: ``[N, 3]`` centreline, cranial first; aorta_radius: ``[N]`` half the
        section diameter at each node.
      max_diameter_mm: ``[]`` maximum outer-wall diameter orthogonal to the centreline
        (measured at load by the caller's measure, :func:`sim.anatomy.labelmap_load.load_volunteer`).
      wall_mm: ``[]`` aorta wall thickness (inside the outer wall).
      layers: ``[3]`` (skin, fat, muscle) thickness painted over generic soft tissue.
      tex_freq: ``[T, 3]`` rad/mm; tex_phase: ``[T]`` rad; texture_amp: ``[]`` (as the
        parametric volunteer: :meth:`sim.anatomy.base.Anatomy.echo_texture` reads them).
    """

    tissue: jax.Array
    voxel_T_patient: jax.Array
    patient_T_ras: jax.Array
    sdf: jax.Array
    sdf_origin: jax.Array
    sdf_spacing: jax.Array
    skin: jax.Array
    skin_origin: jax.Array
    skin_spacing: jax.Array
    aorta_nodes: jax.Array
    aorta_radius: jax.Array
    max_diameter_mm: jax.Array
    wall_mm: jax.Array
    layers: jax.Array
    tex_freq: jax.Array
    tex_phase: jax.Array
    texture_amp: jax.Array

    def aorta_sdf(self, p_mm) -> jax.Array:
        """Signed distance (mm, < 0 inside) to the aorta's outer wall at rest points ``p [..., 3]``.

        Trilinear in the grid. The grid keeps a margin of outside around the aorta, so beyond
        it the distance is the value at the nearest grid point plus the way to it (positive,
        continuous, an over-estimate that only matters far from the vessel).
        """
        p = jnp.asarray(p_mm, jnp.float32)
        u = (p - self.sdf_origin) / self.sdf_spacing
        uc = jnp.clip(u, 0.0, jnp.asarray(self.sdf.shape, jnp.float32) - 1.0)
        inner = map_coordinates(self.sdf, [uc[..., i] for i in range(3)], order=1, mode="nearest")
        return inner + jnp.linalg.norm(u - uc, axis=-1) * self.sdf_spacing

    def skin_z(self, x_mm, y_mm) -> jax.Array:
        """Rest skin height z (mm) above ``(x, y)``, bilinear in the height map (edge value
        beyond it); broadcasts."""
        x, y = jnp.broadcast_arrays(jnp.asarray(x_mm, jnp.float32), jnp.asarray(y_mm, jnp.float32))
        u = (x - self.skin_origin[0]) / self.skin_spacing
        v = (y - self.skin_origin[1]) / self.skin_spacing
        return map_coordinates(self.skin, [u, v], order=1, mode="nearest")

    def map_tissue(self, p_mm) -> jax.Array:
        """``int32 [...]`` tissue of the label map's nearest voxel to rest points ``p [..., 3]``
        (``VISCERA`` outside the map)."""
        p = jnp.asarray(p_mm, jnp.float32)
        ijk = p @ self.voxel_T_patient[:3, :3].T + self.voxel_T_patient[:3, 3]
        idx = jnp.round(ijk).astype(jnp.int32)
        shape = jnp.asarray(self.tissue.shape, jnp.int32)
        inside = jnp.all((idx >= 0) & (idx < shape), axis=-1)
        idx = jnp.clip(idx, 0, shape - 1)
        t = self.tissue[idx[..., 0], idx[..., 1], idx[..., 2]].astype(jnp.int32)
        return jnp.where(inside, t, Tissue.VISCERA)

    def classify(self, p_anatomy, depth_mm, aorta_sd=None) -> jax.Array:
        """Tissue class ``int32 [...]`` from rest points ``p [..., 3]`` and the depth below the
        (moving or probe-conforming) skin ``depth_mm [...]`` (< 0: outside); as
        :meth:`sim.anatomy.phantom.Volunteer.classify`: the map's structures override the depth layers, the aorta
        (from its sdf) overrides everything."""
        p = jnp.asarray(p_anatomy, jnp.float32)
        d = jnp.asarray(depth_mm, jnp.float32)
        t = self.map_tissue(p)
        c = jnp.where(t == Tissue.VISCERA, wall_layers(self.layers, d), t)
        sd = self.aorta_sdf(p) if aorta_sd is None else aorta_sd
        return with_aorta_and_outside(c, sd, self.wall_mm, d)

    def true_max_diameter_mm(self) -> jax.Array:
        """``[]`` maximum outer-wall diameter orthogonal to the centreline, mm (measured at load
        on its ground-truth mesh by the measure :func:`sim.anatomy.labelmap_load.load_volunteer` was given)."""
        return self.max_diameter_mm

    def ground_truth_mesh(self, spacing_mm: float = 1.0, chunk: int = 32768) -> Mesh:
        """The aorta's watertight surface at rest (patient mm): :func:`mesh_from_sdf` of its grid
        (``spacing_mm`` and ``chunk`` unused: the grid is the volunteer's)."""
        return mesh_from_sdf(np.array(self.sdf), np.array(self.sdf_origin), float(self.sdf_spacing))


def mesh_from_sdf(sdf: np.ndarray, origin_mm: np.ndarray, spacing_mm: float, smooth_iters: int = 10) -> Mesh:
    """Watertight surface of ``sdf = 0``: marching cubes, then Taubin smoothing (moves
    vertices only, so the surface stays closed, and does not shrink it as Laplacian
    smoothing would). The grid's outer layer is outside, so every surface closes.

    Args:
      sdf: ``[X, Y, Z]`` signed distance, mm; origin_mm ``[3]``; spacing_mm: grid step.
      smooth_iters: Taubin iterations (10: removes the marching-cubes terracing, moves
        vertices by well under a tenth of a voxel on a smooth surface).
    Returns:
      :class:`inrjax.types.Mesh` in patient mm, faces outward.
    """
    import trimesh
    from skimage import measure

    verts, faces, _, _ = measure.marching_cubes(np.asarray(sdf, np.float32), 0.0, spacing=(float(spacing_mm),) * 3)
    tm = trimesh.Trimesh(verts + np.asarray(origin_mm, np.float64), faces, process=True)
    if smooth_iters:
        trimesh.smoothing.filter_taubin(tm, lamb=0.5, nu=-0.53, iterations=smooth_iters)
    if tm.volume < 0:
        tm.invert()
    return Mesh.from_trimesh(tm)


def sample_texture(key: jax.Array, n: int = 6, amp_range=(0.2, 0.35)):
    """``(tex_freq [n, 3] rad/mm, tex_phase [n] rad, texture_amp [])``: tissue-fixed echo
    texture waves like the parametric volunteer's (wavelengths 4-20 mm), drawn on the host
    from ``key`` (a one-off draw: compiling JAX's sampler would cost seconds on a CPU)."""
    rng = np.random.default_rng(np.asarray(jax.random.key_data(key)).ravel().tolist())
    wavelength = rng.uniform(4.0, 20.0, n)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    freq = d * (2 * np.pi / wavelength)[:, None]
    return (np.float32(freq), np.float32(rng.uniform(0.0, 2 * np.pi, n)),
            np.float32(rng.uniform(amp_range[0], amp_range[1])))
