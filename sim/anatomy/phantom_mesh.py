"""The parametric volunteer's ground-truth aorta mesh: marching cubes of its sdf (host side)."""

from __future__ import annotations

import numpy as np

from inrjax.types import Mesh
from sim.anatomy.base import aorta_sdf_host
from sim.anatomy.tissue import FAR_MM


def sdf_mesh(vol, spacing_mm: float = 1.0, chunk: int = 32768) -> Mesh:
    """Watertight aorta (+ iliacs) surface of a parametric volunteer: marching cubes of
    ``vol.aorta_sdf`` on a narrow band (host side).

    Args:
      vol: one (unbatched) :class:`sim.anatomy.phantom.Volunteer`.
      spacing_mm: grid spacing; vertices lie within ~spacing^2 / (8 r) of the zero set.
      chunk: points per compiled sdf call.
    Returns:
      :class:`inrjax.types.Mesh` in rest patient-frame mm, faces outward (CCW).
    """
    import trimesh
    from skimage import measure

    pts = [np.asarray(vol.aorta_nodes), np.asarray(vol.iliac_nodes).reshape(-1, 3)]
    rad = [np.asarray(vol.aorta_radius), np.asarray(vol.iliac_radius).reshape(-1)]
    if float(vol.has_iliac) == 0:
        pts, rad = pts[:1], rad[:1]
    P, R = np.concatenate(pts), np.concatenate(rad)
    margin = 2.0 * spacing_mm + 1.0  # two voxels of outside all round, for closed surfaces
    lo = (P - R[:, None]).min(0) - margin
    hi = (P + R[:, None]).max(0) + margin
    shape = np.ceil((hi - lo) / spacing_mm).astype(int) + 1
    axes = [lo[i] + spacing_mm * np.arange(shape[i]) for i in range(3)]
    # Narrow band: a coarse pass (4 voxels) finds where the surface can be; the fine
    # grid is evaluated there only. The sdf is 1-Lipschitz (smooth unions keep it below
    # 1), so a coarse |sdf| above the coarse cell diagonal rules the whole cell out.
    step = 4
    cax = [a[::step] for a in axes]
    coarse = aorta_sdf_host(vol, np.stack(np.meshgrid(*cax, indexing="ij"), -1).reshape(-1, 3), chunk)
    coarse = coarse.reshape([len(a) for a in cax])
    up = coarse
    for i in range(3):
        up = np.repeat(up, step, axis=i)
    up = up[: shape[0], : shape[1], : shape[2]]
    band = np.abs(up) < 2.0 * step * spacing_mm * np.sqrt(3.0)
    sdf = np.where(up > 0, FAR_MM, -FAR_MM).astype(np.float32)
    ii = np.nonzero(band)
    pts = np.stack([axes[i][ii[i]] for i in range(3)], -1)
    sdf[ii] = aorta_sdf_host(vol, pts, chunk)
    verts, faces, _, _ = measure.marching_cubes(sdf, 0.0, spacing=(spacing_mm,) * 3)
    tm = trimesh.Trimesh(verts + lo, faces, process=True)
    if tm.volume < 0:
        tm.invert()
    return Mesh.from_trimesh(tm)
