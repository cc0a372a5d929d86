"""The voxel grid: one type for the sampled fields and the compounded volumes.

Voxel ``(i, j, k)`` is centred at ``origin_mm + (i, j, k) * spacing_mm`` (the VTK/ITK
convention), with ``i, j, k`` counting along world ``x, y, z``. Every per-axis tuple of a
:class:`Grid` (origin, spacing, shape) is in that ``(x, y, z)`` order.

A volume on the grid is stored in one of two array layouts:

- ``[nx, ny, nz]`` (:attr:`Grid.shape`), indexed ``[i, j, k]``: the sampled fields
  (:func:`inrjax.sampling.grid.sample_field`), the meshes and the metrics;
- ``[nz, ny, nx]`` (:attr:`Grid.zyx_shape`), indexed ``[k, j, i]``: PLUS compounding
  (:mod:`inrjax.baselines.compounding`), the order of ``SimpleITK.GetArrayFromImage``.

:meth:`Grid.xyz_from_zyx` turns the second into the first.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class Grid:
    """An axis-aligned voxel grid in world mm.

    Attributes:
      origin_mm: ``(x, y, z)`` world position of the centre of voxel (0, 0, 0), mm.
      spacing_mm: ``(sx, sy, sz)`` voxel size, mm.
      shape: ``(nx, ny, nz)`` voxels per axis (the shape of an ``[nx, ny, nz]`` array).
    """

    origin_mm: tuple[float, float, float]
    spacing_mm: tuple[float, float, float]
    shape: tuple[int, int, int]

    @property
    def num_voxels(self) -> int:
        return int(np.prod(self.shape))

    @property
    def zyx_shape(self) -> tuple[int, int, int]:
        """``(nz, ny, nx)``: the shape of a volume stored ``[nz, ny, nx]``."""
        return self.shape[2], self.shape[1], self.shape[0]

    def xyz_from_zyx(self, volume: np.ndarray) -> np.ndarray:
        """The ``[nx, ny, nz, ...]`` view of a volume stored ``[nz, ny, nx, ...]``."""
        if tuple(volume.shape[:3]) != self.zyx_shape:
            raise ValueError(f"volume of shape {volume.shape} is not [nz, ny, nx] = {list(self.zyx_shape)}")
        return volume.swapaxes(0, 2)

    def voxel_centres(self, flat_index: np.ndarray) -> np.ndarray:
        """World mm ``[K, 3]`` of the voxels with flat indices ``[K]`` into an ``[nx, ny, nz]`` array."""
        ijk = np.stack(np.unravel_index(flat_index, self.shape), -1)
        return np.asarray(self.origin_mm) + ijk * np.asarray(self.spacing_mm)

    def index_T_world(self) -> np.ndarray:
        """``[4, 4]``: world mm -> continuous voxel index ``(i, j, k)`` (PLUS's ``VolumePixFromRef``)."""
        A = np.diag([*self.spacing_mm, 1.0])
        A[:3, 3] = self.origin_mm
        return np.linalg.inv(A)

    @classmethod
    def covering(cls, lo_mm, hi_mm, spacing_mm: float | tuple, max_voxels_per_axis: int = 512) -> "Grid":
        """The grid of isotropic (or given) spacing whose voxel centres span ``[lo, hi]``."""
        lo, hi = np.asarray(lo_mm, float), np.asarray(hi_mm, float)
        sp = np.broadcast_to(np.asarray(spacing_mm, float), (3,))
        shape = np.maximum(np.ceil((hi - lo) / sp).astype(int) + 1, 2)
        if (shape > max_voxels_per_axis).any():
            raise ValueError(
                f"Grid.covering: {tuple(shape)} voxels at spacing {tuple(sp)} mm exceeds "
                f"{max_voxels_per_axis} per axis; raise the spacing"
            )
        centre = 0.5 * (lo + hi)
        origin = centre - 0.5 * (shape - 1) * sp
        return cls(tuple(origin), tuple(sp), tuple(int(s) for s in shape))
