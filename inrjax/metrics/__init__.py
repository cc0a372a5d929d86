"""Metrics of a reconstruction (paper Sec. III and beyond): roughness, accuracy vs truth, AAA diameter."""

from inrjax.metrics.diameter import diameter_error, max_diameter
from inrjax.metrics.roughness import mean_edge_length, mesh_volume, roughness, umbrella_laplacian
from inrjax.metrics.surface import accuracy, dice, point_to_mesh_distance, surface_distances, voxelize
from inrjax.metrics.tube_centreline import centreline

__all__ = [
    "accuracy", "centreline", "diameter_error", "dice", "max_diameter", "mean_edge_length", "mesh_volume",
    "point_to_mesh_distance", "roughness", "surface_distances", "umbrella_laplacian", "voxelize",
]
