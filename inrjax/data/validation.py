"""Validation of a :class:`~inrjax.types.Sweep`: one clear error per kind of bad input.

Every error is a :class:`SweepError` (also ``inrjax.types.SweepError``) whose message names the field
and, where it applies, the first offending frame index.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # annotations only: inrjax.types imports this module
    from inrjax.types import Sweep

# Tolerance on R^T R = I for a pose to count as rigid: float32 round-off on a
# pose chain of a few matrices stays far below this, a scaled or sheared
# matrix does not.
RIGID_TOL = 1e-4


class SweepError(ValueError):
    """A sweep (or sweep file) is malformed; the message names frame and field."""


def _first_bad(mask: np.ndarray) -> int:
    """Index of the first True along axis 0 of a per-frame boolean array."""
    return int(np.flatnonzero(mask)[0])


def check_finite(name: str, arr: np.ndarray) -> None:
    """Raise if ``arr`` ``[N, ...]`` holds NaN or inf, naming the first bad frame."""
    arr = np.asarray(arr)
    if not np.issubdtype(arr.dtype, np.floating):
        return
    bad = ~np.isfinite(arr.reshape(arr.shape[0], -1)).all(axis=1)
    if bad.any():
        raise SweepError(f"{name}: frame {_first_bad(bad)} contains NaN or inf")


def check_rigid(name: str, T: np.ndarray, *, tol: float = RIGID_TOL) -> None:
    """Raise unless every ``T[i]`` (``[N, 4, 4]``) is a proper rigid transform.

    Checks the bottom row is (0, 0, 0, 1), ``R^T R = I`` within ``tol`` and ``det R = +1``.
    """
    T = np.asarray(T, np.float64)
    if T.ndim != 3 or T.shape[1:] != (4, 4):
        raise SweepError(f"{name}: expected shape [N, 4, 4], got {list(T.shape)}")
    check_finite(name, T)
    bottom = np.abs(T[:, 3, :] - np.array([0.0, 0.0, 0.0, 1.0])).max(axis=1) > tol
    if bottom.any():
        i = _first_bad(bottom)
        raise SweepError(f"{name}: frame {i} bottom row is {T[i, 3].tolist()}, not (0, 0, 0, 1)")
    R = T[:, :3, :3]
    ortho_err = np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3)).max(axis=(1, 2))
    if (ortho_err > tol).any():
        i = _first_bad(ortho_err > tol)
        raise SweepError(
            f"{name}: frame {i} rotation is not orthonormal (max |R^T R - I| = {ortho_err[i]:.3g})"
        )
    det = np.linalg.det(R)
    if (det < 0).any():
        i = _first_bad(det < 0)
        raise SweepError(f"{name}: frame {i} rotation has det = {det[i]:.3g} (a reflection, not a rotation)")


def validate_sweep(sweep: Sweep, *, require_labels: bool = True) -> None:
    """Check shapes, dtypes, finiteness, rigidity and ordering of every field of ``sweep``."""
    frames, labels = np.asarray(sweep.frames), np.asarray(sweep.labels)
    if frames.ndim != 3:
        raise SweepError(f"frames: expected shape [N, H, W], got {list(frames.shape)}")
    n = frames.shape[0]
    if n == 0:
        raise SweepError("frames: the sweep has zero frames")
    if labels.shape != frames.shape:
        raise SweepError(
            f"labels: shape {list(labels.shape)} differs from frames shape {list(frames.shape)}"
        )
    g = sweep.geometry
    if frames.shape[1:] != (g.height_px, g.width_px):
        raise SweepError(
            f"frames: image size {frames.shape[2]}x{frames.shape[1]} (WxH) differs from "
            f"geometry {g.width_px}x{g.height_px}"
        )
    check_finite("frames", frames)
    if not np.issubdtype(frames.dtype, np.floating):
        raise SweepError(f"frames: dtype {frames.dtype} is not float intensities in [0, 1] or uint8 grey levels")
    outside = ((frames < 0) | (frames > 1)).reshape(n, -1).any(axis=1)
    if outside.any():
        i = _first_bad(outside)
        raise SweepError(f"frames: frame {i} has intensities in [{frames[i].min():.4g}, {frames[i].max():.4g}], "
                         "outside [0, 1] (float frames are intensities in [0, 1]; uint8 frames are scaled by 1/255)")
    if not np.issubdtype(labels.dtype, np.integer):
        raise SweepError(f"labels: dtype must be integer, got {labels.dtype}")
    out = (labels < 0) | (labels >= sweep.num_classes)
    per_frame = out.reshape(n, -1).any(axis=1)
    if per_frame.any():
        i = _first_bad(per_frame)
        raise SweepError(
            f"labels: frame {i} has values outside [0, {sweep.num_classes - 1}] "
            f"(min {labels[i].min()}, max {labels[i].max()})"
        )
    if require_labels and not (labels != 0).any():
        raise SweepError("labels: every frame is all background (0) but labels are required")

    P_T_I = np.asarray(sweep.P_T_I, np.float64)
    if P_T_I.shape != (4, 4):
        raise SweepError(f"P_T_I: expected shape [4, 4], got {list(P_T_I.shape)}")
    if not np.isfinite(P_T_I).all():
        raise SweepError("P_T_I: contains NaN or inf")
    if abs(np.linalg.det(P_T_I[:3, :3])) < 1e-12:
        raise SweepError("P_T_I: calibration matrix is singular")
    W_T_I = np.asarray(sweep.W_T_I, np.float64)
    if W_T_I.shape != (n, 4, 4):
        raise SweepError(f"W_T_I: expected shape [{n}, 4, 4], got {list(W_T_I.shape)}")
    check_finite("W_T_I", W_T_I)
    # Rigidity is a property of the probe pose; the calibration may scale.
    check_rigid("W_T_I (probe pose W_T_I @ inv(P_T_I))", W_T_I @ np.linalg.inv(P_T_I))

    t = np.asarray(sweep.timestamps)
    if t.shape != (n,):
        raise SweepError(f"timestamps: expected shape [{n}], got {list(t.shape)}")
    if not np.isfinite(t).all():
        raise SweepError(f"timestamps: frame {_first_bad(~np.isfinite(t))} is NaN or inf")
    if n > 1 and (np.diff(t) <= 0).any():
        i = _first_bad(np.diff(t) <= 0) + 1
        raise SweepError(
            f"timestamps: frame {i} at {t[i]:.6f} s is not after frame {i - 1} at {t[i - 1]:.6f} s"
        )
    valid = np.asarray(sweep.valid)
    if valid.shape != (n,) or valid.dtype != bool:
        raise SweepError(f"valid: expected bool [{n}], got {valid.dtype} {list(valid.shape)}")
    if not valid.any():
        raise SweepError("valid: no frame is marked valid")
    for name, want in (("trajectory", (n, 3)), ("force", (n,)), ("button", (n,))):
        arr = getattr(sweep, name)
        if arr is None:
            continue
        arr = np.asarray(arr)
        if arr.shape != want:
            raise SweepError(f"{name}: expected shape {list(want)}, got {list(arr.shape)}")
        check_finite(name, arr)
    if sweep.pixel_mask is not None:
        mask = np.asarray(sweep.pixel_mask)
        if mask.shape != frames.shape[1:] or mask.dtype != bool:
            raise SweepError(f"pixel_mask: expected bool {list(frames.shape[1:])} (the frames' H, W), got "
                             f"{mask.dtype} {list(mask.shape)}")
        if not mask.any():
            raise SweepError("pixel_mask: no pixel carries data (the fan or clip rectangle is empty)")
