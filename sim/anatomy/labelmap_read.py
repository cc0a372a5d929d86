"""Read a NIfTI label map and its label table (host side): the first steps of
:func:`sim.anatomy.labelmap_load.load_volunteer`.

  1. Read the map and its affine (nibabel; the sform, else the qform: any orientation,
     spacing, even shear). A map without either, or with a singular one, is refused.
  2. Map labels to tissue classes by a table ``{tissue name: ids}``; unlisted labels are
     generic soft tissue. ``aorta`` is required; ``body`` marks the body outline.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from sim.anatomy.tissue import Tissue

# Tissue names of the label table (``aorta`` becomes the sdf; ``body`` is soft tissue that
# also gives the skin outline).
TISSUE_NAMES = {
    "aorta": Tissue.VISCERA, "body": Tissue.VISCERA, "viscera": Tissue.VISCERA, "skin": Tissue.SKIN,
    "fat": Tissue.FAT, "muscle": Tissue.MUSCLE, "ivc": Tissue.IVC, "bone": Tissue.BONE,
    "disc": Tissue.DISC, "gas": Tissue.GAS,
}

# NIfTI world (RAS+: x to the patient's right, y anterior, z superior) -> patient frame
# (x to the patient's left, y head, z anterior). Proper rotation (det +1).
PATIENT_R_RAS = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])


def read_labelmap(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """``(labels [I, J, K] int32, ras_T_voxel [4, 4] float64)`` of a NIfTI label map.

    Raises:
      FileNotFoundError: no such file.
      ValueError: not NIfTI, not 3D, non-integer or negative labels, no affine (sform and
        qform codes both 0), a singular or non-finite affine, or every voxel 0.
    """
    import nibabel as nib

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: label map not found")
    try:
        img = nib.load(str(path))
    except Exception as e:  # nibabel raises several types for unreadable files
        raise ValueError(f"{path}: not a readable NIfTI label map ({e})") from e
    if not isinstance(img, (nib.Nifti1Image, nib.Nifti2Image)):
        raise ValueError(f"{path}: not a NIfTI image ({type(img).__name__}); write the label map as .nii or .nii.gz")
    sform, s_code = img.header.get_sform(coded=True)
    qform, q_code = img.header.get_qform(coded=True)
    affine = sform if s_code > 0 else qform if q_code > 0 else None
    if affine is None:
        raise ValueError(f"{path}: the label map has no affine (sform_code and qform_code are 0), so its voxels "
                         "cannot be placed in mm; save it with the affine of its CT")
    affine = np.asarray(affine, np.float64)
    det = np.linalg.det(affine[:3, :3]) if np.isfinite(affine).all() else 0.0
    if abs(det) < 1e-6:  # mm^3 per voxel: a real map has ~0.1-10
        raise ValueError(f"{path}: the label map's affine is singular or not finite (det = {det:.3g}):\n{affine}")
    data = np.asanyarray(img.dataobj)
    while data.ndim > 3 and data.shape[-1] == 1:
        data = data[..., 0]
    if data.ndim != 3:
        raise ValueError(f"{path}: expected a 3D label map, got shape {data.shape}")
    if np.issubdtype(data.dtype, np.floating):
        if not np.all(np.isfinite(data)) or not np.array_equal(data, np.round(data)):
            raise ValueError(f"{path}: labels must be integers, got non-integer {data.dtype} values")
    data = np.asarray(data, np.int32)
    if not data.any():
        raise ValueError(f"{path}: the label map is empty (every voxel is 0)")
    if data.min() < 0:
        raise ValueError(f"{path}: labels must be >= 0, found {data.min()}")
    return data, affine


def parse_ids(value, what: str) -> list[int]:
    """Label ids from ``id``, ``[ids]``, ``"a-b"`` (inclusive) or a list mixing them."""
    if value is None:
        return []
    items = value if isinstance(value, (list, tuple)) else [value]
    out: list[int] = []
    for v in items:
        if isinstance(v, str) and "-" in v.strip()[1:]:
            a, b = v.split("-", 1)
            out.extend(range(int(a), int(b) + 1))
        else:
            try:
                out.append(int(v))
            except (TypeError, ValueError):
                raise ValueError(f"volunteer.labels.{what}: {v!r} is not a label id or an 'a-b' range") from None
    return out


def tissue_table(labels: dict[str, Any]) -> dict[str, list[int]]:
    """``{tissue name: [ids]}`` checked: known names, ``aorta`` present, no id twice."""
    unknown = sorted(set(labels) - set(TISSUE_NAMES))
    if unknown:
        raise ValueError(f"volunteer.labels: unknown tissue names {unknown}; known: {sorted(TISSUE_NAMES)}")
    table = {k: parse_ids(v, k) for k, v in labels.items()}
    if not table.get("aorta"):
        raise ValueError("volunteer.labels.aorta: the aorta's label id(s) are required")
    seen: dict[int, str] = {}
    for name, ids in table.items():
        for i in ids:
            if i in seen and seen[i] != name:
                raise ValueError(f"volunteer.labels: label {i} is listed under both {seen[i]!r} and {name!r}")
            seen[i] = name
    return table
