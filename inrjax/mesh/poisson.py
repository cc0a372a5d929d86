"""Screened Poisson surface reconstruction (pymeshlab) and the paper's meshing chain (Sec. II-D).

Chain: label point cloud -> per-slice convex-hull boundary -> farthest-point
thinning to ``k`` points -> outward normals -> screened Poisson -> largest
component, with a report of whether it is watertight.
"""

from __future__ import annotations

import numpy as np
import trimesh

from inrjax.mesh import boundary as boundary_lib
from inrjax.mesh.fps import fps_numpy
from inrjax.mesh.normals import outward_normals
from inrjax.mesh.volume import LabelVolume, MeshingError, finish_mesh, vessel_only
from inrjax.types import Mesh


def screened_poisson(
    points: np.ndarray, normals: np.ndarray, *, depth: int = 8, pointweight: float = 4.0,
    samplespernode: float = 1.5, scale: float = 1.5,
) -> tuple[Mesh, dict]:
    """Screened Poisson reconstruction of oriented points (Kazhdan & Hoppe 2013, via MeshLab).

    Args:
      points: ``[N, 3]`` mm. normals: ``[N, 3]`` outward unit normals.
      depth: octree depth; the finest cell is about ``scale * extent / 2^depth``.
      pointweight: screening weight (interpolation strength of the points).
      samplespernode: minimum points per octree node (higher smooths noisy points).
      scale: ratio of the reconstruction cube to the points' bounding cube; 1.5 leaves room for
        the caps beyond the first and last slice (1.1 clips them open).
    Returns:
      ``(mesh, info)``: largest component, oriented outward; info as
      :func:`inrjax.mesh.volume.finish_mesh`.
    """
    points = np.asarray(points, np.float64)
    normals = np.asarray(normals, np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or normals.shape != points.shape:
        raise MeshingError(f"points/normals: expected two [N, 3], got {list(points.shape)}, {list(normals.shape)}")
    if len(points) < 10:
        raise MeshingError(f"points: screened Poisson needs at least 10 points, got {len(points)}")
    import pymeshlab  # lazy: the GPU machine has no pymeshlab (mesh by cubes there)

    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=points, v_normals_matrix=normals))
    ms.generate_surface_reconstruction_screened_poisson(
        depth=depth, pointweight=pointweight, samplespernode=samplespernode, scale=scale, preclean=True,
        threads=1,  # the test machine has 2 shared cores
    )
    m = ms.current_mesh()
    tm = trimesh.Trimesh(m.vertex_matrix().copy(), m.face_matrix().copy(), process=True)
    return finish_mesh(tm)


def fps_count_for_spacing(b: boundary_lib.SliceBoundary, spacing_mm: float) -> int:
    """Farthest-point count giving one point per ``spacing_mm^2`` of the vessel's surface.

    The surface is estimated from the slices' hulls: sum over slices of the equivalent
    circle's perimeter ``2 pi r`` times the slice pitch (the median step between slices).
    A fixed count (the paper's 4000) spreads thinner over a longer or wider vessel, and the
    Poisson mesh, whose vertices follow the points' density, coarsens with it; the raw
    Laplacian roughness grows with edge length squared.
    """
    if not spacing_mm > 0:
        raise ValueError(f"mesh.fps_spacing_mm: must be > 0 mm, got {spacing_mm}")
    ok = b.radii_mm > 0
    coord = np.sort(b.centroids_mm[ok, b.sweep_axis])
    pitch = float(np.median(np.diff(coord))) if len(coord) > 1 else 1.0
    area = float(np.sum(2.0 * np.pi * b.radii_mm[ok]) * pitch)
    return int(np.ceil(area / spacing_mm**2))


def reconstruct_points(
    points: np.ndarray, slice_ids: np.ndarray, sweep_axis: int, *, k: int = 4000,
    spacing_mm: float | None = None, resample_mm: float | None = 0.5, normal_k: int = 12,
    depth: int = 8, pointweight: float = 4.0, clip_to_slices: bool = True,
    area_radii_mm: np.ndarray | None = None,
) -> tuple[Mesh, dict]:
    """The paper's chain from a label point cloud with slice ids.

    Args:
      points: ``[N, 3]`` label points in world mm. slice_ids: ``[N]`` int slice of each.
      sweep_axis: world axis the slices are taken across.
      k: farthest-point count (all boundary points if fewer).
      spacing_mm: if given, replaces ``k`` by :func:`fps_count_for_spacing` (a point density
        instead of a count, so that meshes of vessels of different size have alike edges).
      resample_mm: perimeter spacing of the hull polygons (None: hull vertices only).
      normal_k, depth, pointweight: see :func:`outward_normals`, :func:`screened_poisson`.
      clip_to_slices: cut the surface at the first and last slice (:func:`clip_to_slab`).
      area_radii_mm: ``[S]`` per-slice equivalent radius of the labelled region, if known
        (:func:`inrjax.mesh.boundary.area_radii`): info then adds ``hull_excess_mm``.
    Returns:
      ``(mesh, info)``; info adds ``n_boundary_points`` and ``n_fps_points``.
    """
    b = boundary_lib.hull_boundary(points, slice_ids, sweep_axis, resample_mm)
    if spacing_mm is not None:
        k = fps_count_for_spacing(b, spacing_mm)
    kk = max(1, min(k, len(b.points)))
    idx = fps_numpy(b.points, kk)
    p, s = b.points[idx], b.slice_ids[idx]
    n = outward_normals(p, s, b, k=normal_k)
    mesh, info = screened_poisson(p, n, depth=depth, pointweight=pointweight)
    if clip_to_slices:
        coord = b.points[:, sweep_axis]
        mesh, info = clip_to_slab(mesh, sweep_axis, float(coord.min()), float(coord.max()))
    info.update(n_boundary_points=int(len(b.points)), n_fps_points=int(kk))
    if area_radii_mm is not None:
        info["hull_excess_mm"] = boundary_lib.hull_excess_mm(b.radii_mm, area_radii_mm)
    return mesh, info


def clip_to_slab(mesh: Mesh, axis: int, lo_mm: float, hi_mm: float) -> tuple[Mesh, dict]:
    """Cut ``mesh`` to ``lo_mm <= x[axis] <= hi_mm`` and close both cuts with flat caps.

    Poisson closes the surface with round caps that reach several mm past the first and last
    slice (13 mm on a simulated free-breathing sweep): surface nobody imaged, which inflates
    the volume and the distance to a truth that ends where the sweep does.
    """
    tm = mesh.to_trimesh()
    e = np.zeros(3)
    e[axis] = 1.0
    for origin, normal in ((lo_mm * e, e), (hi_mm * e, -e)):
        v, f = trimesh.intersections.slice_faces_plane(tm.vertices, tm.faces, plane_normal=normal,
                                                       plane_origin=origin)[:2]
        cut = trimesh.Trimesh(v, f, process=True)
        if len(cut.faces) == 0:
            raise MeshingError(f"clip_to_slab: nothing of the mesh lies in [{lo_mm:.1f}, {hi_mm:.1f}] mm")
        cut.merge_vertices()
        tm = fan_caps(cut)
    return finish_mesh(tm)


def fan_caps(tm: trimesh.Trimesh) -> trimesh.Trimesh:
    """Close every boundary loop of ``tm`` with a fan of triangles from the loop's centroid.

    A vessel cut across its axis leaves near-convex loops, for which a centroid fan is a valid
    cap. (trimesh's own capping needs shapely, which this project does not otherwise use.)
    Each cap triangle runs its boundary edge backwards, so the winding stays consistent.
    """
    edges = tm.edges  # [3F, 2], in face winding order
    once = trimesh.grouping.group_rows(tm.edges_sorted, require_count=1)
    if len(once) == 0:
        return tm
    boundary = edges[once]
    loops = trimesh.graph.connected_components(boundary, min_len=3)
    verts, faces = [tm.vertices], [tm.faces]
    n = len(tm.vertices)
    for loop in loops:
        in_loop = np.isin(boundary[:, 0], loop)
        centre = tm.vertices[loop].mean(axis=0)
        e = boundary[in_loop]
        faces.append(np.column_stack([e[:, 1], e[:, 0], np.full(len(e), n)]))
        verts.append(centre[None])
        n += 1
    return trimesh.Trimesh(np.concatenate(verts), np.concatenate(faces), process=True)


def reconstruct_paper(
    volume: LabelVolume, *, level: float = 0.5, subvoxel: bool = True, **kwargs
) -> tuple[Mesh, dict]:
    """The paper's meshing from a label-probability volume (Sec. II-D).

    Args:
      volume: sampled field; slices are taken across ``volume.sweep_axis``.
      level: label threshold.
      subvoxel: take each slice's points from its sub-voxel iso-contour (default) instead of
        the voxel centres above ``level`` (the literal point cloud, biased inward by up to half
        a voxel).
      **kwargs: passed to :func:`reconstruct_points`.
    """
    volume = vessel_only(volume, level)
    pts, ids = (boundary_lib.contour_points if subvoxel else boundary_lib.label_points)(volume, level)
    return reconstruct_points(pts, ids, volume.sweep_axis, area_radii_mm=boundary_lib.area_radii(
        volume.prob, volume.spacing_mm, volume.sweep_axis, level), **kwargs)
