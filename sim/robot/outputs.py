"""What one simulated sweep leaves behind: its acceptance numbers (:func:`summarize`) and files
(``sweep.npz``, ``logs.npz``, ``aorta_gt.ply``, ``summary.json``, ``trajectory.png``)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import jax
import numpy as np

from inrjax.data import pose_chain
from inrjax.types import Sweep
from sim.anatomy.base import Anatomy
from sim.robot import model as rb
from sim.robot.loop import MM, FrameLog


def summarize(logs: FrameLog) -> dict[str, float]:
    """Acceptance numbers of one rollout (issue 4): force tracking after contact, centring,
    coverage, breathing in the AP trajectory; and the segmenter's quality in the loop
    (:mod:`sim.segmenter.metrics` over the same frames: Dice of aorta frames, failed frames)."""
    from sim.segmenter import metrics as segmenter_metrics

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


def save_outputs(out_dir: str | Path, sweep: Sweep, logs: FrameLog, vol: Anatomy) -> dict[str, Path]:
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
    mesh = vol.ground_truth_mesh()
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
