"""The pose chain of paper eq. 1: ``W_T_I = W_T_E @ E_T_P @ P_T_I``, and rigid helpers."""

from __future__ import annotations

import numpy as np


def image_to_world(W_T_E: np.ndarray, E_T_P: np.ndarray, P_T_I: np.ndarray) -> np.ndarray:
    """Compose paper eq. 1.

    Args:
      W_T_E: ``[..., 4, 4]`` flange poses in the world (robot base), mm.
      E_T_P: ``[4, 4]`` probe mount (flange -> probe tip), mm.
      P_T_I: ``[4, 4]`` calibration (pixels -> probe mm).
    Returns:
      ``[..., 4, 4]`` ``W_T_I``.
    """
    return np.asarray(W_T_E) @ np.asarray(E_T_P) @ np.asarray(P_T_I)


def rigid(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Homogeneous ``[..., 4, 4]`` from rotations ``[..., 3, 3]`` and translations ``[..., 3]``."""
    R, t = np.asarray(R, np.float64), np.asarray(t, np.float64)
    T = np.zeros(R.shape[:-2] + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1.0
    return T


def rigid_inverse(T: np.ndarray) -> np.ndarray:
    """Inverse of rigid transforms ``[..., 4, 4]`` without a general matrix inverse."""
    R = np.swapaxes(T[..., :3, :3], -1, -2)
    return rigid(R, -np.einsum("...ij,...j->...i", R, T[..., :3, 3]))


def rotation_about(axis: np.ndarray, angle_rad: float) -> np.ndarray:
    """Rotation matrix ``[3, 3]`` about a unit ``axis`` (Rodrigues)."""
    a = np.asarray(axis, np.float64)
    a = a / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle_rad) * K + (1 - np.cos(angle_rad)) * K @ K


def apply(T: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Apply ``T [4, 4]`` to points ``p [..., 3]``."""
    T = np.asarray(T)
    return np.asarray(p) @ T[:3, :3].T + T[:3, 3]
