"""Meshing of the sampled field: the paper's hull/FPS/normals/Poisson chain and marching cubes (Sec. II-D)."""

from inrjax.mesh.boundary import SliceBoundary, contour_points, hull_boundary, label_points
from inrjax.mesh.cubes import marching_cubes
from inrjax.mesh.fps import farthest_point_sampling, fps_numpy
from inrjax.mesh.normals import outward_normals, pca_normals
from inrjax.mesh.poisson import reconstruct_paper, reconstruct_points, screened_poisson
from inrjax.mesh.volume import LabelVolume, MeshingError, finish_mesh

__all__ = [
    "LabelVolume", "MeshingError", "SliceBoundary", "contour_points", "farthest_point_sampling",
    "finish_mesh", "fps_numpy", "hull_boundary", "label_points", "marching_cubes", "outward_normals",
    "pca_normals", "reconstruct_paper", "reconstruct_points", "screened_poisson",
]
