"""How far a sweep's poses are from the truth (simulated tracking errors, issue 35).

A frame's error is taken at its image centre (the aorta's depth, about) and as the angle of its
rotation error. The images cannot see a correction common to every frame (the whole
reconstruction moves with it, :mod:`inrjax.inr.pose_refine`), so the error is also reported with
the sweep's common part removed: the mean translation error and the mean rotation error
(``scipy``'s rotation mean) taken out, what is left is the frame-to-frame error.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def _rotations(W_T_I: np.ndarray) -> np.ndarray:
    """``[N, 3, 3]`` the rotation parts of pixel -> world poses (columns scaled by pixel size)."""
    R = np.asarray(W_T_I, np.float64)[:, :3, :3]
    return R / np.linalg.norm(R, axis=1, keepdims=True)


def pose_errors(W_T_I: np.ndarray, W_T_I_true: np.ndarray, image_shape: tuple[int, int],
                frames: np.ndarray) -> dict[str, float]:
    """Errors of poses ``W_T_I [N, 4, 4]`` against ``W_T_I_true [N, 4, 4]`` over ``frames`` (indices).

    Returns ``{pose_error_mm, pose_error_deg}`` (means over the frames: the distance of the image
    centre's world points, the rotation error's angle) and ``{pose_error_relative_mm,
    pose_error_relative_deg}`` (the same with the sweep's mean error removed).
    """
    h, w = image_shape
    centre = np.array([0.5 * (w - 1), 0.5 * (h - 1), 0.0, 1.0])
    est, true = np.asarray(W_T_I, np.float64)[frames], np.asarray(W_T_I_true, np.float64)[frames]
    e = (est @ centre - true @ centre)[:, :3]
    rel = Rotation.from_matrix(_rotations(est) @ np.transpose(_rotations(true), (0, 2, 1)))
    common = rel.mean()
    return {"pose_error_mm": float(np.mean(np.linalg.norm(e, axis=-1))),
            "pose_error_deg": float(np.degrees(np.mean(rel.magnitude()))),
            "pose_error_relative_mm": float(np.mean(np.linalg.norm(e - e.mean(0), axis=-1))),
            "pose_error_relative_deg": float(np.degrees(np.mean((common.inv() * rel).magnitude())))}


def refined_pose_errors(fit, states: list, data, sweep, W_T_I_true: np.ndarray, train_mask: np.ndarray) -> dict[str, float]:
    """:func:`pose_errors` over the training frames of the sweep's recorded poses (``*_before``)
    and of each seed's refined ones (``*_after``, the seed mean; ``fit.corrections.corrected_poses``
    without the breathing correction)."""
    frames = np.flatnonzero(train_mask)
    before = pose_errors(sweep.W_T_I, W_T_I_true, sweep.image_shape, frames)
    after = [pose_errors(fit.corrections.corrected_poses(st.kept_params, data, sweep.W_T_I, breathing=False),
                         W_T_I_true, sweep.image_shape, frames) for st in states]
    return {**{f"{k}_before": v for k, v in before.items()},
            **{f"{k}_after": float(np.mean([a[k] for a in after])) for k in before}}
