"""The closed robotic-ultrasound loop: physics, imaging, segmentation, control -> ``Sweep``.

One rollout is one jitted program (``make_rollout(cfg) -> rollout(key, vol, breath)``):
an outer ``lax.scan`` over ultrasound frames, each an inner ``lax.scan`` of ``mjx.step``
physics substeps under Cartesian impedance control (:mod:`sim.robot.control`), then a B-mode
frame (:func:`sim.imaging.ultrasound.simulate_frame`) at the probe pose, its segmentation
(the emulated :func:`sim.segmenter.emulated.segment`, or with ``learned_segmenter`` set the trained
network of :mod:`sim.segmenter.learned`, called inside the same jitted step) and one
visual-servo update on that mask that sets the probe's lateral / longitudinal velocity
for the next frame. It is pure in ``(key, vol, breath)``,
so ``jit(vmap(rollout))`` runs a cohort of volunteers in one program.

Modules: :mod:`sim.robot.config` (settings), :mod:`sim.robot.loop` (the jitted program,
skin contact), this one (sweeps), :mod:`sim.robot.outputs` (summary, files, plot).

Breathing modes need no flag: in ``breath_hold`` mode (a breathing table with holds) the
robot moves and frames are kept only while the button is pressed; in free mode (no holds
in the table) it always moves and keeps frames. Before first contact and after the stop
condition no frames are kept.

Frames (DESIGN.md): the rollout works in W metres; :func:`to_sweep` converts to mm:
``W_T_I = W_T_E @ E_T_P @ P_T_I`` and ``trajectory`` = probe tip in W.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
from typing import Any

import jax
import numpy as np

from inrjax.data import calibration, pose_chain
from inrjax.types import Sweep
from sim import breathing as br
from sim.anatomy.base import SDF_EXACT_BELOW_MM, Anatomy
from sim.robot import model as rb
from sim.robot.config import RolloutConfig, load_robot
from sim.robot.loop import MM, FrameLog, make_rollout, run_host_loop
from sim.world import tracking

logger = logging.getLogger(__name__)


def to_sweep(cfg: RolloutConfig, logs: FrameLog, robot: rb.Robot, metadata: dict | None = None,
             tracking_seed: int = 0) -> Sweep:
    """The kept frames of one (unbatched) rollout as an :class:`inrjax.types.Sweep` in W mm.

    ``labels`` are the segmenter masks (what a real pipeline would have); the truth stays
    in the logs. ``W_T_I = W_T_E @ E_T_P @ P_T_I`` (paper eq. 1), ``trajectory`` = probe
    tip in W (mm), ``force`` = contact force along the probe axis (N). With the world's
    ``tracking`` source on, the poses are the recorded ones (:mod:`sim.world.tracking`, errors
    drawn from ``tracking_seed``), not the true ones of the logs; the true ones are then kept in
    ``metadata["W_T_I_true"]`` (``[N][4][4]`` mm, nested lists).
    """
    lg = jax.tree_util.tree_map(np.asarray, logs)
    keep = lg.keep.astype(bool)
    geom = cfg.ultrasound.geometry()
    P_T_I = calibration.probe_T_image(geom)
    W_T_E = lg.W_T_E.astype(np.float64)
    W_T_E[:, :3, 3] *= MM
    E_T_P = rb.E_T_P_mm(robot)
    extra = {}
    if cfg.world.on("tracking"):
        extra["W_T_I_true"] = pose_chain.image_to_world(W_T_E[keep], E_T_P, P_T_I).tolist()
        W_T_E, E_T_P = tracking.recorded_chain(cfg.world.tracking, robot, W_T_E, lg.qpos, lg.t_s, tracking_seed)
    W_T_E = W_T_E[keep]
    W_T_I = pose_chain.image_to_world(W_T_E, E_T_P, P_T_I)
    tip = (W_T_E @ E_T_P)[:, :3, 3]
    meta = {"source": "sim.rollout", "frame": "W (robot base), mm", "segmenter": cfg.segmenter_name,
            "W_T_patient": rb.W_T_PATIENT_MM.tolist(), "frame_rate_hz": cfg.frame_rate_hz,
            "world": cfg.world.name}
    meta.update(metadata or {})
    meta.update(extra)
    return Sweep(
        frames=lg.image[keep].astype(np.float32), labels=lg.mask[keep].astype(np.int32),
        W_T_I=W_T_I, P_T_I=P_T_I, timestamps=lg.t_s[keep].astype(np.float64),
        valid=np.ones(int(keep.sum()), bool), geometry=geom, num_classes=2, trajectory=tip,
        force=lg.force_n[keep].astype(np.float64), button=lg.button[keep].astype(bool), metadata=meta,
    )


@functools.lru_cache(maxsize=8)
def cached_rollout(cfg: RolloutConfig) -> tuple[rb.Robot, Any]:
    """``(robot, rollout)`` built once per config, so repeated sweeps in one process (a Hydra
    multirun over volunteers) reuse one compiled frame step instead of compiling it again."""
    robot = load_robot(cfg)
    return robot, make_rollout(cfg, robot)


def rollout_sweep(
    cfg: RolloutConfig, vol: Anatomy, breath: br.BreathingParams, key: jax.Array,
    robot: rb.Robot | None = None, metadata: dict | None = None, host_loop: bool | None = None,
) -> tuple[Sweep, FrameLog]:
    """Simulate one sweep: ``(Sweep in W mm, per-frame logs)``.

    ``host_loop`` (default: on CPU) runs the frames with :func:`run_host_loop`, else the
    whole loop is one jitted program.
    """
    if robot is None:
        robot, rollout = cached_rollout(cfg)
    else:
        rollout = make_rollout(cfg, robot)
    if host_loop is None:
        host_loop = jax.default_backend() == "cpu"
    logs = run_host_loop(rollout, key, vol, breath) if host_loop else jax.jit(rollout)(key, vol, breath)
    margin = float(np.min(np.asarray(logs.sdf_margin_mm)))
    if margin < SDF_EXACT_BELOW_MM:
        logger.warning("the aorta sdf over %d segments was not exact in every frame (margin %.1f < %.1f mm): "
                       "simulating the sweep again over all of them", cfg.ultrasound.sdf_segments, margin,
                       SDF_EXACT_BELOW_MM)
        exact = dataclasses.replace(cfg, ultrasound=dataclasses.replace(cfg.ultrasound, sdf_segments=0))
        return rollout_sweep(exact, vol, breath, key, robot, metadata, host_loop)
    seed = int(jax.random.randint(jax.random.fold_in(key, 0x7AC), (), 0, 2**31 - 1)) if cfg.world.on("tracking") else 0
    return to_sweep(cfg, logs, robot, metadata, tracking_seed=seed), logs
