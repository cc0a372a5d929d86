"""Write and read volumes (NIfTI ``.nii``/``.nii.gz``, MetaImage ``.mha``) with SimpleITK.

Arrays here are indexed ``[X, Y, Z]`` (world axes); ITK stores ``[Z, Y, X]``, so we
transpose at this boundary only. The world frame is written as ITK's physical space
(which 3D Slicer reads as LPS): a volume and the tracked frames exported in the same
world frame overlay in Slicer.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from inrjax.io.atomic import atomic_path


def write_volume(
    path: str | os.PathLike,
    array_xyz: np.ndarray,
    origin_mm,
    spacing_mm,
    direction: np.ndarray | None = None,
    compress: bool = True,
) -> Path:
    """Write ``array_xyz [X, Y, Z]`` with voxel (0,0,0) centred at ``origin_mm``; atomic."""
    import SimpleITK as sitk  # lazily: a run that writes no volumes needs no SimpleITK (GPU machine)

    arr = np.asarray(array_xyz)
    if arr.ndim != 3:
        raise ValueError(f"write_volume: expected a 3D [X, Y, Z] array, got shape {arr.shape}")
    if arr.dtype == np.bool_:
        arr = arr.astype(np.uint8)
    img = sitk.GetImageFromArray(np.ascontiguousarray(arr.transpose(2, 1, 0)))
    img.SetOrigin(tuple(float(v) for v in origin_mm))
    img.SetSpacing(tuple(float(v) for v in spacing_mm))
    img.SetDirection(tuple(np.eye(3).ravel() if direction is None else np.asarray(direction, float).ravel()))
    path = Path(path)
    with atomic_path(path) as tmp:
        sitk.WriteImage(img, str(tmp), useCompression=compress)
    return path


def read_volume(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Return ``(array [X, Y, Z], origin [3], spacing [3], direction [3, 3])``."""
    import SimpleITK as sitk

    img = sitk.ReadImage(str(path))
    arr = sitk.GetArrayFromImage(img).transpose(2, 1, 0)
    return arr, np.array(img.GetOrigin()), np.array(img.GetSpacing()), np.array(img.GetDirection()).reshape(3, 3)
