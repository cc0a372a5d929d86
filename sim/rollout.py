"""The closed robotic-ultrasound loop: physics, imaging, segmentation, control -> ``Sweep``.

One rollout is one jitted program (``make_rollout(cfg) -> rollout(key, vol, breath)``):
an outer ``lax.scan`` over ultrasound frames, each an inner ``lax.scan`` of ``mjx.step``
physics substeps under Cartesian impedance control (:mod:`sim.control`), then a B-mode
frame (:func:`sim.ultrasound.simulate_frame`) at the probe pose, its segmentation
(the emulated :func:`sim.segmenter.segment`, or with ``learned_segmenter`` set the trained
network of :mod:`sim.learned_segmenter`, called inside the same jitted step) and one
visual-servo update on that mask that sets the probe's lateral / longitudinal velocity
for the next frame. It is pure in ``(key, vol, breath)``,
so ``jit(vmap(rollout))`` runs a cohort of volunteers in one program.

Skin contact: the ``skin`` mocap plane of the MJCF is set, every substep, to the tangent
plane of the volunteer's skin (:func:`sim.phantom.skin_z`) directly below the probe tip,
lifted by the breathing offset (:func:`sim.breathing.skin_offset_mm`). MuJoCo's contact
with that plane is therefore the phantom's moving skin to first order, without any
per-volunteer model edits (the plane is data, not model).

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
import json
import logging
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct
from mujoco import mjx

from inrjax.data import calibration, pose_chain
from inrjax.types import Sweep
from sim import breathing as br
from sim import control
from sim import learned_segmenter as lseg
from sim import phantom as ph
from sim import robot as rb
from sim import segmenter as seg
from sim import ultrasound as us

logger = logging.getLogger(__name__)

MM = 1000.0  # mm per m


@dataclasses.dataclass(frozen=True)
class RolloutConfig:
    """Static settings of one rollout (hashable).

    Attributes:
      n_frames: frames simulated (static length; the sweep is the kept subset), count.
      frame_rate_hz: ultrasound frame rate, Hz; substeps per frame = 1 / (rate * dt).
      timestep_s: physics step, s.
      solver_iterations, ls_iterations: MuJoCo constraint-solver iterations and line-search
        steps; None keeps the MJCF's (1 and 4).
      start_offset_mm: start this far along the sweep direction from the aorta's cranial
        end, mm (the manual placement of the paper).
      start_lateral_mm: initial lateral misplacement of the probe from the aorta, mm.
      start_height_mm: initial gap between the probe face and the skin, mm.
      contact_force_n: contact force above which the probe counts as in contact, N.
      impedance, servo: controller gains.
      ultrasound: imaging settings.
      segmenter: the emulated segmenter's failure settings (used when
        ``learned_segmenter`` is None).
      learned_segmenter: segment with a trained network instead (YAML:
        ``segmenter.kind: learned``, ``segmenter.checkpoint``, ``segmenter.threshold``).
    """

    n_frames: int = 600
    frame_rate_hz: float = 10.0
    timestep_s: float = 0.002
    solver_iterations: int | None = None
    ls_iterations: int | None = None
    start_offset_mm: float = 0.0
    start_lateral_mm: float = 3.0
    start_height_mm: float = 2.0
    contact_force_n: float = 1.0
    impedance: control.ImpedanceConfig = control.ImpedanceConfig()
    servo: control.ServoConfig = control.ServoConfig()
    ultrasound: us.UltrasoundConfig = us.UltrasoundConfig(width_px=128, height_px=128)
    segmenter: seg.SegmenterConfig = seg.SegmenterConfig()
    learned_segmenter: lseg.LearnedSegmenterConfig | None = None

    @property
    def segmenter_name(self) -> str:
        """``"emulated"`` or ``"learned:<checkpoint dir>"``."""
        return "emulated" if self.learned_segmenter is None else f"learned:{self.learned_segmenter.path}"

    @property
    def substeps(self) -> int:
        return int(round(1.0 / (self.frame_rate_hz * self.timestep_s)))

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "RolloutConfig":
        """From the plain keys of ``configs/sim/*.yaml``. ``segmenter.kind`` (``emulated`` |
        ``learned``) picks the segmenter; ``checkpoint`` / ``threshold`` go to the learned
        one, the other keys to :class:`sim.segmenter.SegmenterConfig`."""
        d = dict(d)
        if isinstance(d.get("segmenter"), dict):
            s = dict(d["segmenter"])
            kind = s.pop("kind", "emulated")
            learned = {k: s.pop(k) for k in ("checkpoint", "threshold") if k in s}
            if kind == "learned":
                d["learned_segmenter"] = lseg.LearnedSegmenterConfig(**learned)
            elif kind != "emulated":
                raise ValueError(f"sim.segmenter.kind must be 'emulated' or 'learned', got {kind!r}")
            d["segmenter"] = s
        sub = {
            "impedance": control.ImpedanceConfig, "servo": control.ServoConfig,
            "ultrasound": us.UltrasoundConfig.from_dict, "segmenter": seg.SegmenterConfig.from_dict,
        }
        for k, f in sub.items():
            if k in d and isinstance(d[k], dict):
                v = d[k]
                if k == "ultrasound" and "opening_angle_deg" in v:
                    v = dict(v)
                    v["opening_angle_rad"] = float(np.deg2rad(v.pop("opening_angle_deg")))
                d[k] = f(**v) if isinstance(f, type) else f(v)
        return cls(**d)


def load_robot(cfg: RolloutConfig) -> rb.Robot:
    """The robot model at the rollout's physics settings (step, solver iterations, probe face)."""
    return rb.load_model(timestep_s=cfg.timestep_s, probe_radius_mm=cfg.ultrasound.radius_mm,
                         solver_iterations=cfg.solver_iterations, ls_iterations=cfg.ls_iterations)


@struct.dataclass
class FrameLog:
    """Per-frame outputs of the loop (leading axis = frame), W metres unless noted."""

    image: jax.Array  # [H, W] float32 B-mode
    mask: jax.Array  # [H, W] int8 segmenter output
    label: jax.Array  # [H, W] int8 ground-truth label
    W_T_E: jax.Array  # [4, 4] flange pose, m
    W_T_P: jax.Array  # [4, 4] probe-tip pose, m
    t_s: jax.Array  # [] time of the pose and the image, s
    force_n: jax.Array  # [] contact force along the probe axis at the frame, N
    force_mean_n: jax.Array  # [] mean contact force over the frame's substeps, N
    button: jax.Array  # [] bool, breath-hold button
    gate: jax.Array  # [] bool, robot allowed to move (free mode, or button held)
    contact: jax.Array  # [] bool, in contact (force > contact_force_n)
    keep: jax.Array  # [] bool, frame goes into the sweep
    stopped: jax.Array  # [] bool, end condition fired (latched)
    has_aorta: jax.Array  # [] bool, segmenter mask shows aorta
    true_offset_mm: jax.Array  # [] lateral offset of the TRUE aorta centroid from the image centre, mm
    mask_offset_mm: jax.Array  # [] same for the segmenter mask (NaN if empty), mm
    skin_mm: jax.Array  # [] skin breathing offset, mm
    tip_setpoint: jax.Array  # [3] impedance set-point, m
    sdf_margin_mm: jax.Array  # [] the image's culled-sdf margin (us.sdf_margin_mm; inf: all segments), mm


@struct.dataclass
class _Carry:
    d: mjx.Data
    imp: control.ImpedanceState
    servo: control.ServoState
    vel: jax.Array  # [3] set-point velocity commanded by the servo, m/s
    contact_seen: jax.Array
    tip_prev_mm: jax.Array  # [3] probe tip at the previous frame, patient mm


def _patient_T_W() -> np.ndarray:
    return pose_chain.rigid_inverse(rb.W_T_PATIENT_MM)


def skin_plane(vol: ph.Volunteer, breath: br.BreathingParams, tip_W_m: jax.Array, t_s):
    """Tangent plane of the moving skin below the tip: ``(pos_W [3] m, quat [4], z_mm)``.

    The plane's z axis is the outward skin normal (W), from a central difference of
    ``skin_z`` with a 1 mm step (the dome's curvature radius is > 150 mm, so the tangent
    is exact to well under 0.01 mm at the contact point).
    """
    P_T_W = jnp.asarray(_patient_T_W(), jnp.float32)
    W_T_Pa = jnp.asarray(rb.W_T_PATIENT_MM, jnp.float32)
    p = P_T_W[:3, :3] @ (tip_W_m * MM) + P_T_W[:3, 3]
    x, y = p[0], p[1]
    h = 1.0  # mm, finite-difference step
    z = ph.skin_z(vol, x, y) + br.skin_offset_mm(breath, t_s)
    gx = (ph.skin_z(vol, x + h, y) - ph.skin_z(vol, x - h, y)) / (2 * h)
    gy = (ph.skin_z(vol, x, y + h) - ph.skin_z(vol, x, y - h)) / (2 * h)
    n = W_T_Pa[:3, :3] @ jnp.stack([-gx, -gy, jnp.ones_like(gx)])
    n = n / jnp.linalg.norm(n)
    quat = jnp.stack([1.0 + n[2], -n[1], n[0], jnp.zeros_like(n[0])])  # e_z -> n
    quat = quat / jnp.linalg.norm(quat)
    pos = (W_T_Pa[:3, :3] @ jnp.stack([x, y, z]) + W_T_Pa[:3, 3]) / MM
    return pos, quat, n


def start_pose(cfg: RolloutConfig, vol: ph.Volunteer, breath: br.BreathingParams, robot: rb.Robot):
    """Initial probe pose ``W_T_P [4, 4]`` (m), joints ``q [7]`` (rad), the sweep's
    longitudinal direction ``[3]`` and lateral axis ``[3]`` (W, unit).

    The probe points straight down (transverse image, columns along W x) above the aorta's
    cranial end, ``start_offset_mm`` along the sweep, ``start_lateral_mm`` to the side and
    ``start_height_mm`` above the skin (as it is at t = 0); the sweep direction is the cranial-to-caudal chord
    of the aorta projected on the horizontal plane.
    """
    a, b = ph.aorta_start_end(vol)
    W_T_Pa = jnp.asarray(rb.W_T_PATIENT_MM, jnp.float32)
    chord = W_T_Pa[:3, :3] @ (b - a)
    direction = chord.at[2].set(0.0)
    direction = direction / jnp.linalg.norm(direction)
    lateral = jnp.array([1.0, 0.0, 0.0], jnp.float32)  # probe x = W x (see probe_down_pose)
    p0 = a + W_T_Pa[:3, :3].T @ (cfg.start_offset_mm * direction + cfg.start_lateral_mm * lateral)
    z = ph.skin_z(vol, p0[0], p0[1]) + br.skin_offset_mm(breath, 0.0) + cfg.start_height_mm
    tip = (W_T_Pa[:3, :3] @ jnp.stack([p0[0], p0[1], z]) + W_T_Pa[:3, 3]) / MM
    W_T_P = rb.probe_down_pose(tip)
    q = rb.solve_ik(W_T_P, jnp.asarray(robot.E_T_P, jnp.float32))
    return W_T_P, q, direction, lateral


def _contact_force(d: mjx.Data, n_W: jax.Array, z_P: jax.Array) -> jax.Array:
    """Normal force of the probe/skin pair projected on the probe axis, N (>= 0).

    Reads MJX's efc rows of the contacts (condim 1: one row = the normal force each).
    """
    con = d._impl.contact
    f = jnp.where(con.efc_address >= 0, d._impl.efc_force[jnp.maximum(con.efc_address, 0)], 0.0)
    return f.sum() * jnp.abs(jnp.dot(n_W, z_P))


def make_rollout(cfg: RolloutConfig, robot: rb.Robot | None = None):
    """Build ``rollout(key, vol, breath) -> FrameLog`` (leading axis ``n_frames``), pure.

    ``robot`` defaults to :func:`load_robot` (``cfg``'s physics step, solver iterations and
    probe face radius). Wrap with ``jax.jit`` (and ``jax.vmap`` over volunteers).
    """
    robot = robot or load_robot(cfg)
    m = robot.mjx_model
    dt = float(robot.mj_model.opt.timestep)
    n_sub = cfg.substeps
    geom = cfg.ultrasound.geometry()
    P_T_I = calibration.probe_T_image(geom)
    sx, _ = calibration.pixel_spacing_mm(geom)
    col_mm = jnp.asarray((np.arange(geom.width_px) - (geom.width_px - 1) / 2.0) * sx, jnp.float32)
    P_T_W = jnp.asarray(_patient_T_W(), jnp.float32)
    frame_dt = 1.0 / cfg.frame_rate_hz
    if cfg.learned_segmenter is None:
        segment = functools.partial(seg.segment, cfg=cfg.segmenter)
    else:  # loads the checkpoint now; the network's parameters are constants of the jitted step
        segment = lseg.make_segment(cfg.learned_segmenter, cfg.ultrasound)

    def tip_pose(d):
        return rb.site_pose(d.site_xpos[robot.tip_site], d.site_xmat[robot.tip_site])

    def substep(vol, breath, carry, _):
        d, imp, vel = carry
        W_T_P = tip_pose(d)
        t = d.time
        pos, quat, n = skin_plane(vol, breath, W_T_P[:3, 3], t)
        jp, jr = mjx.jac(m, d, W_T_P[:3, 3], robot.probe_body)
        J = jnp.concatenate([jp.T, jr.T])
        imp = control.move_setpoint(imp, vel * dt)
        imp, tau = control.impedance_update(cfg.impedance, imp, W_T_P, J, d.qpos, d.qvel, d.qfrc_bias, dt)
        d = d.replace(
            ctrl=tau, mocap_pos=d.mocap_pos.at[robot.skin_mocap].set(pos),
            mocap_quat=d.mocap_quat.at[robot.skin_mocap].set(quat),
        )
        d = mjx.step(m, d)
        # d's kinematics/forces now belong to the state the step started from (time t)
        f = _contact_force(d, n, W_T_P[:3, 2])
        return (d, imp, vel), f

    def frame(vol, breath, axes, carry: _Carry, key):
        direction, lateral_axis = axes
        (d, imp, _), forces = jax.lax.scan(
            functools.partial(substep, vol, breath), (carry.d, carry.imp, carry.vel), None, length=n_sub
        )
        t = d.time - dt  # the time of d's kinematics (see substep)
        W_T_P = tip_pose(d)
        W_T_E = rb.site_pose(d.site_xpos[robot.flange_site], d.site_xmat[robot.flange_site])
        W_T_P_mm = W_T_P.at[:3, 3].multiply(MM)
        Pa_T_P = P_T_W @ W_T_P_mm
        k_img, k_seg = jax.random.split(key)
        image, label = us.simulate_frame(vol, breath, Pa_T_P, t, k_img, cfg.ultrasound)
        # anatomy speed relative to the probe over the last frame, mm/s
        anat_v = (br.anatomy_offset_mm(breath, t) - br.anatomy_offset_mm(breath, t - frame_dt)) / frame_dt
        probe_v = (Pa_T_P[:3, 3] - carry.tip_prev_mm) / frame_dt
        speed = jnp.linalg.norm(anat_v - probe_v)
        mask = segment(label, image, k_seg, motion_speed_mm_s=speed)
        force = forces[-1]
        contact = force > cfg.contact_force_n
        contact_seen = carry.contact_seen | contact
        button = br.button(breath, t)
        gate = button | ~jnp.any(breath.hold)
        active = contact & gate
        stopped_before = carry.servo.stopped
        lat_mm = jnp.dot(W_T_P_mm[:3, 3], lateral_axis)
        servo, out = control.servo_update(cfg.servo, carry.servo, mask, col_mm, lat_mm, active)
        vel = (out.lateral_mm * lateral_axis + out.longitudinal_mm * direction) / MM / frame_dt
        keep = active & ~stopped_before
        true_off, _ = control.mask_centroid(label, col_mm)
        log = FrameLog(
            image=image, mask=mask.astype(jnp.int8), label=label.astype(jnp.int8), W_T_E=W_T_E,
            W_T_P=W_T_P, t_s=t, force_n=force, force_mean_n=forces.mean(), button=button, gate=gate,
            contact=contact, keep=keep, stopped=out.stopped, has_aorta=out.has_aorta,
            true_offset_mm=true_off, mask_offset_mm=out.centroid_offset_mm,
            skin_mm=br.skin_offset_mm(breath, t), tip_setpoint=imp.x_d,
            sdf_margin_mm=us.sdf_margin_mm(vol, breath, Pa_T_P, t, cfg.ultrasound),
        )
        new = _Carry(d=d, imp=imp, servo=servo, vel=vel, contact_seen=contact_seen, tip_prev_mm=Pa_T_P[:3, 3])
        return new, log

    def init(key: jax.Array, vol: ph.Volunteer, breath: br.BreathingParams):
        """``(carry, frame_keys [n_frames, 2], axes)`` at t = 0: probe above the aorta."""
        W_T_P0, q0, direction, lateral_axis = start_pose(cfg, vol, breath, robot)
        d = mjx.make_data(m).replace(qpos=q0)
        pos, quat, _ = skin_plane(vol, breath, W_T_P0[:3, 3], 0.0)
        d = d.replace(
            mocap_pos=d.mocap_pos.at[robot.skin_mocap].set(pos),
            mocap_quat=d.mocap_quat.at[robot.skin_mocap].set(quat),
        )
        d = mjx.forward(m, d)
        carry = _Carry(
            d=d, imp=control.impedance_init(W_T_P0, q0), servo=control.servo_init(cfg.servo),
            vel=jnp.zeros(3), contact_seen=jnp.bool_(False),
            tip_prev_mm=(P_T_W @ W_T_P0.at[:3, 3].multiply(MM))[:3, 3],
        )
        return carry, jax.random.split(key, cfg.n_frames), (direction, lateral_axis)

    def rollout(key: jax.Array, vol: ph.Volunteer, breath: br.BreathingParams) -> FrameLog:
        carry, keys, axes = init(key, vol, breath)
        _, logs = jax.lax.scan(functools.partial(frame, vol, breath, axes), carry, keys)
        return logs

    rollout.init = init
    rollout.frame = frame
    return rollout


def run_host_loop(rollout, key: jax.Array, vol: ph.Volunteer, breath: br.BreathingParams) -> FrameLog:
    """Same result as ``jit(rollout)(key, vol, breath)``, with the frame loop on the host:
    one compiled frame step (its substeps a ``lax.scan``) called ``n_frames`` times.

    On XLA:CPU a ``lax.scan`` of frames around the ``lax.scan`` of ``mjx.step`` runs ~30x
    slower per physics step than the inner scan alone (measured: 20 ms vs 0.7 ms per step
    on 2 cores); the host loop costs one dispatch per frame instead. Use the one-program
    :func:`make_rollout` path for ``vmap`` on an accelerator.
    """
    carry, keys, axes = jax.jit(rollout.init)(key, vol, breath)
    return run_frames(jax.jit(rollout.frame), vol, breath, axes, carry, keys)


def run_frames(step, vol, breath, axes, carry, keys: jax.Array) -> FrameLog:
    """The host frame loop: ``step(vol, breath, axes, carry, key) -> (carry, log)`` (a compiled
    :func:`make_rollout` frame step) called once per row of ``keys`` ``[n_frames, ...]``; the
    logs stacked along a leading frame axis."""
    logs = []
    for k in keys:
        carry, log = step(vol, breath, axes, carry, k)
        logs.append(log)
    return jax.tree_util.tree_map(lambda *x: jnp.stack(x), *logs)


def to_sweep(cfg: RolloutConfig, logs: FrameLog, robot: rb.Robot, metadata: dict | None = None) -> Sweep:
    """The kept frames of one (unbatched) rollout as an :class:`inrjax.types.Sweep` in W mm.

    ``labels`` are the segmenter masks (what a real pipeline would have); the truth stays
    in the logs. ``W_T_I = W_T_E @ E_T_P @ P_T_I`` (paper eq. 1), ``trajectory`` = probe
    tip in W (mm), ``force`` = contact force along the probe axis (N).
    """
    lg = jax.tree_util.tree_map(np.asarray, logs)
    keep = lg.keep.astype(bool)
    geom = cfg.ultrasound.geometry()
    P_T_I = calibration.probe_T_image(geom)
    W_T_E = lg.W_T_E[keep].astype(np.float64)
    W_T_E[:, :3, 3] *= MM
    W_T_I = pose_chain.image_to_world(W_T_E, rb.E_T_P_mm(robot), P_T_I)
    tip = (W_T_E @ rb.E_T_P_mm(robot))[:, :3, 3]
    meta = {"source": "sim.rollout", "frame": "W (robot base), mm", "segmenter": cfg.segmenter_name,
            "W_T_patient": rb.W_T_PATIENT_MM.tolist(), "frame_rate_hz": cfg.frame_rate_hz}
    meta.update(metadata or {})
    return Sweep(
        frames=lg.image[keep].astype(np.float32), labels=lg.mask[keep].astype(np.int32),
        W_T_I=W_T_I, P_T_I=P_T_I, timestamps=lg.t_s[keep].astype(np.float64),
        valid=np.ones(int(keep.sum()), bool), geometry=geom, num_classes=2, trajectory=tip,
        force=lg.force_n[keep].astype(np.float64), button=lg.button[keep].astype(bool), metadata=meta,
    )


def summarize(logs: FrameLog) -> dict[str, float]:
    """Acceptance numbers of one rollout (issue 4): force tracking after contact, centring,
    coverage, breathing in the AP trajectory; and the segmenter's quality in the loop
    (:mod:`sim.segmenter_metrics` over the same frames: Dice of aorta frames, failed frames)."""
    from sim import segmenter_metrics

    lg = jax.tree_util.tree_map(np.asarray, logs)
    first = np.argmax(lg.contact) if lg.contact.any() else len(lg.contact)
    after = np.arange(len(lg.contact)) >= first
    run = after & ~lg.stopped & lg.gate
    f = lg.force_n[run]
    aorta = run & (lg.label.reshape(len(lg.label), -1).sum(1) > 0)
    off = np.abs(lg.true_offset_mm[aorta])
    z = lg.W_T_P[:, 2, 3] * MM
    seg = segmenter_metrics.summarize(segmenter_metrics.frame_scores(lg.mask[run], lg.label[run]))
    return {
        "frames": int(len(lg.t_s)), "kept": int(lg.keep.sum()),
        "first_contact_frame": int(first),
        "force_mean_n": float(f.mean()) if f.size else float("nan"),
        "force_std_n": float(f.std()) if f.size else float("nan"),
        "force_within_1n": float(np.mean(np.abs(f - 5.0) <= 1.0)) if f.size else float("nan"),
        "centre_error_mean_mm": float(off.mean()) if off.size else float("nan"),
        "centre_within_5mm": float(np.mean(off <= 5.0)) if off.size else float("nan"),
        "stopped": bool(lg.stopped[-1]),
        "stop_time_s": float(lg.t_s[np.argmax(lg.stopped)]) if lg.stopped.any() else float("nan"),
        "tip_z_ptp_mm": float(np.ptp(z[run])) if run.any() else float("nan"),
        "kept_tip_z_ptp_mm": float(np.ptp(z[lg.keep])) if lg.keep.any() else float("nan"),
        "seg_dice_mean": seg["dice_mean"], "seg_failed_rate": seg["failed_rate"],
    }


@functools.lru_cache(maxsize=8)
def cached_rollout(cfg: RolloutConfig) -> tuple[rb.Robot, Any]:
    """``(robot, rollout)`` built once per config, so repeated sweeps in one process (a Hydra
    multirun over volunteers) reuse one compiled frame step instead of compiling it again."""
    robot = load_robot(cfg)
    return robot, make_rollout(cfg, robot)


def rollout_sweep(
    cfg: RolloutConfig, vol: ph.Volunteer, breath: br.BreathingParams, key: jax.Array,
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
    if margin < ph.SDF_EXACT_BELOW_MM:
        logger.warning("the aorta sdf over %d segments was not exact in every frame (margin %.1f < %.1f mm): "
                       "simulating the sweep again over all of them", cfg.ultrasound.sdf_segments, margin,
                       ph.SDF_EXACT_BELOW_MM)
        exact = dataclasses.replace(cfg, ultrasound=dataclasses.replace(cfg.ultrasound, sdf_segments=0))
        return rollout_sweep(exact, vol, breath, key, robot, metadata, host_loop)
    return to_sweep(cfg, logs, robot, metadata), logs


def save_outputs(out_dir: str | Path, sweep: Sweep, logs: FrameLog, vol: ph.Volunteer) -> dict[str, Path]:
    """Write ``sweep.npz``, ``logs.npz`` (per-frame scalars and poses), the ground-truth
    aorta mesh in W mm (``aorta_gt.ply``), ``summary.json`` and ``trajectory.png``."""
    from inrjax.data.sweeps import save_sweep

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"sweep": save_sweep(sweep, out / "sweep.npz")}
    lg = jax.tree_util.tree_map(np.asarray, logs)
    scalars = {k: v for k, v in dataclasses.asdict(lg).items() if k not in ("image", "mask", "label")}
    np.savez_compressed(out / "logs.npz", **scalars)
    paths["logs"] = out / "logs.npz"
    mesh = ph.ground_truth_mesh(vol)
    mesh.vertices = pose_chain.apply(rb.W_T_PATIENT_MM, mesh.vertices)
    mesh.to_trimesh().export(str(out / "aorta_gt.ply"))
    paths["mesh"] = out / "aorta_gt.ply"
    (out / "summary.json").write_text(json.dumps(summarize(logs), indent=2))
    paths["summary"] = out / "summary.json"
    paths["plot"] = plot_trajectory(logs, out / "trajectory.png")
    return paths


def plot_trajectory(logs: FrameLog, path: str | Path) -> Path:
    """PNG: probe-tip AP height (W z, mm) and skin breathing offset over time, and the
    contact force, with kept frames marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lg = jax.tree_util.tree_map(np.asarray, logs)
    t, z = lg.t_s, lg.W_T_P[:, 2, 3] * MM
    fig, ax = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    ax[0].plot(t, z, label="probe tip z (W)")
    ax[0].plot(t[lg.keep], z[lg.keep], ".", ms=2, label="kept frames")
    ax[0].set_ylabel("AP height, mm")
    ax[0].legend(loc="upper right")
    ax[1].plot(t, lg.force_n, label="contact force")
    ax[1].axhspan(4.0, 6.0, color="g", alpha=0.15, label="5 +- 1 N")
    ax[1].set_ylabel("force, N")
    ax[1].set_xlabel("time, s")
    ax[1].legend(loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)
