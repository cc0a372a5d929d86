"""``data=sim``: the robotic sweep of a simulated volunteer (``sim/``), cached, with its truth.

The only module of the run that imports the simulator.
"""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path

import jax
import numpy as np

from inrjax.data.cache import cache_key, cached_sweep, file_digest, source_digest
from inrjax.metrics.diameter import max_diameter
from inrjax.types import Sweep, Truth
import sim
from sim.anatomy import volunteers
from sim.robot import model as robot
from sim.robot import rollout
from sim.robot.config import RolloutConfig

log = logging.getLogger(__name__)


def sim_settings(cfg) -> dict:
    """The robot loop's settings of a run's :class:`inrjax.app.config.Config`: its ``sim`` group
    with its ``world`` (the keys of :meth:`sim.robot.config.RolloutConfig.from_dict`)."""
    return {**dict(cfg.sim or {}), "world": dataclasses.asdict(cfg.world)}


def rollout_inputs(volunteer: dict | None, sim_cfg: dict | None):
    """``(volunteer, RolloutConfig, key, mode)`` of the robotic sweep that :func:`simulate` runs
    (also for tools that re-run it with its frame log: experiments.mask_error)."""
    v = volunteers.build(volunteer, measure=max_diameter)  # parametric preset or CT label map
    rcfg = RolloutConfig.from_dict(dict(sim_cfg or {}))
    key = jax.random.fold_in(jax.random.PRNGKey(v.seed), 2)
    mode = (dict(volunteer or {}).get("breathing") or {}).get("mode", "free")
    return v, rcfg, key, mode


def simulate(volunteer: dict | None, sim_cfg: dict | None, cache_dir: str | None) -> tuple[Sweep, Truth]:
    """Simulate a sweep of ``volunteer`` with the robot loop of ``sim_cfg`` (from ``cache_dir``
    when the same volunteer, settings and simulator source ran before).

    The ground truth is the volunteer's aorta at rest (exhale), in the world frame W.
    """
    v, rcfg, key, mode = rollout_inputs(volunteer, sim_cfg)

    def roll():
        # host loop on every backend: one compiled frame step serves any n_frames (a breath-hold
        # scan is longer) and every volunteer; one sweep gains nothing from a whole-scan program
        return rollout.rollout_sweep(rcfg, v.vol, v.breath, key, metadata={"volunteer": v.name, "mode": mode},
                                     host_loop=True)[0]

    inputs = {"volunteer": volunteer, "sim": dict(sim_cfg or {})}
    if (volunteer or {}).get("path"):  # a label map: its bytes, not just its name
        inputs["volunteer_file"] = file_digest(volunteer["path"])
    ckey = cache_key(inputs, source_digest(Path(sim.__file__).parent))
    sweep, hit = cached_sweep(cache_dir, ckey, roll)
    if hit:
        log.info("simulated sweep from the cache (%s)", ckey)
    patient_T_W = np.linalg.inv(robot.W_T_PATIENT_MM)

    def sdf(points_w):
        pts = np.asarray(points_w, np.float64)
        return v.sdf(pts @ patient_T_W[:3, :3].T + patient_T_W[:3, 3])

    # sim.breathing: the anatomy moves by d(t) (0, -cc_per_ap, ap_fraction) in the patient frame; in a
    # world with non-rigid breathing (sim/world/breathing_field.py) that is the deep anatomy's motion at
    # the aorta's mid-point, and the field varies about it (so the oracle is no longer exact there)
    b = v.breath
    w_patient = np.array([0.0, -float(b.cc_per_ap), float(b.ap_fraction)])
    w_world = robot.W_T_PATIENT_MM[:3, :3] @ w_patient
    true_poses = sweep.metadata.get("W_T_I_true")
    return sweep.validate(), Truth(phantom=v.vol, sdf=sdf, max_diameter_mm=v.max_diameter_mm,
                                   motion_w=[float(x) for x in w_world],
                                   W_T_I=None if true_poses is None else np.asarray(true_poses, np.float64),
                                   breathing_map=breathing_map(rcfg, v, float(sweep.timestamps[0])))


def breathing_map(rcfg: RolloutConfig, v, t0_s: float):
    """The simulator's true breathing as :attr:`Truth.breathing_map`: world points seen ``t`` s
    after the sweep's first frame (at ``t0_s``) -> the exhale anatomy's (world mm), JAX."""
    import jax.numpy as jnp

    from sim.world import tissue

    W_T_pat = jnp.asarray(robot.W_T_PATIENT_MM, jnp.float32)
    pat_T_W = jnp.asarray(np.linalg.inv(robot.W_T_PATIENT_MM), jnp.float32)

    def one(p_w, t):
        p = pat_T_W[:3, :3] @ p_w + pat_T_W[:3, 3]
        q = tissue.breathing_rest_map(rcfg.world, v.vol, v.breath, t + t0_s)(p)
        return W_T_pat[:3, :3] @ q + W_T_pat[:3, 3]

    return jax.vmap(one)
