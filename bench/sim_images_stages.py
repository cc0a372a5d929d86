"""Where one B-mode frame's time goes, for 1 volunteer and V vmapped (benchmark, not a test).

Issue 3 asks for near-linear gain over 8 vmapped volunteers; one frame each (the robot
loop's granularity) gives about 4x on the H100. This times the stages of
:func:`sim.ultrasound.simulate_frame` separately, one frame per volunteer, so the stage
whose time grows with V (work) can be told from the ones that stay flat (launch latency):

  scanlines   phantom queries along the rays (tissue class, aorta sdf, texture) [L, S]
  polar       scanlines + echo model, PSF, envelope, log compression [L, S]
  convert     scan conversion of a given polar image to [H, W]
  label       ground-truth label at the pixel centres [H, W] (aorta sdf per pixel)
  frame       the whole simulate_frame

and prints XLA's cost analysis (flops, bytes accessed) of each for one volunteer.

    python bench/sim_images_stages.py [--volunteers 8] [--size 256] [--repeats 20]
"""

from __future__ import annotations

import argparse
import time

import jax
import jax.numpy as jnp
import numpy as np

from sim import breathing as br
from sim import phantom as ph
from sim import ultrasound as us


def label_culled(vol, breath, pose, t, cfg: us.UltrasoundConfig, k: int):
    """Prototype: :func:`sim.ultrasound.label_image` with the aorta sdf over only the ``k``
    centreline segments nearest the image plane (iliacs in full): is the sdf the work?"""
    off = br.anatomy_offset_mm(breath, t)
    pts = jnp.asarray(us.pixel_points_probe(cfg), jnp.float32) @ pose[:3, :3].T + pose[:3, 3] - off
    n, r = vol.aorta_nodes, vol.aorta_radius
    d = (n - (pose[:3, 3] - off)) @ pose[:3, 1]
    key = jnp.where(d[:-1] * d[1:] <= 0, 0.0, jnp.minimum(jnp.abs(d[:-1]), jnp.abs(d[1:]))) - jnp.maximum(r[:-1], r[1:])
    idx = jax.lax.top_k(-key, k)[1]
    sd = jnp.min(ph._round_cones(pts, n[idx], n[idx + 1], r[idx], r[idx + 1]), 0)
    il = ph._smin(ph._tube_sdf(pts, vol.iliac_nodes[0], vol.iliac_radius[0]),
                  ph._tube_sdf(pts, vol.iliac_nodes[1], vol.iliac_radius[1]), 4.0)
    sd = ph._smin(sd, jnp.where(vol.has_iliac > 0, il, ph.FAR_MM), 4.0)
    return ((sd < 0) & us._scan_conversion(cfg)[4]).astype(jnp.int32)


def stage_fns(cfg: us.UltrasoundConfig) -> dict:
    """Name -> ``(vol, breath, pose [4, 4], t_s, key, polar [L, S]) -> array`` per stage."""

    def scanlines(vol, breath, pose, t, key, polar):
        contact = us._contact(vol, breath, pose, t, cfg)
        return us._scanlines(vol, pose, br.anatomy_offset_mm(breath, t), br.skin_offset_mm(breath, t),
                             contact, cfg)

    return {
        "scanlines": scanlines,
        "polar": lambda vol, breath, pose, t, key, polar: us.simulate_polar(vol, breath, pose, t, key, cfg)[0],
        "convert": lambda vol, breath, pose, t, key, polar: us.scan_convert(polar, cfg),
        "label": lambda vol, breath, pose, t, key, polar: us.label_image(vol, breath, pose, t, cfg),
        "label_k32": lambda vol, breath, pose, t, key, polar: label_culled(vol, breath, pose, t, cfg, 32),
        "label_k16": lambda vol, breath, pose, t, key, polar: label_culled(vol, breath, pose, t, cfg, 16),
        "frame": lambda vol, breath, pose, t, key, polar: us.simulate_frame(vol, breath, pose, t, key, cfg),
    }


def best_time(f, args, repeats: int) -> float:
    jax.block_until_ready(f(*args))
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(f(*args))
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--volunteers", type=int, default=8)
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--repeats", type=int, default=20)
    a = ap.parse_args()
    cfg = us.UltrasoundConfig(width_px=a.size, height_px=a.size)
    print(f"device: {jax.devices()[0]}  image {a.size}x{a.size}, {cfg.n_lines} lines x {cfg.n_samples} samples")
    V = a.volunteers
    keys = jax.random.split(jax.random.PRNGKey(1), V)
    vols = jax.vmap(ph.sample_volunteer, in_axes=(0, None))(keys, ph.v1().anatomy)
    breaths = jax.vmap(br.sample_breathing, in_axes=(0, None))(keys, ph.v1().breathing)
    c = jax.vmap(lambda v: ph.aorta_centreline(v, 8)[4])(vols)
    poses = jax.vmap(lambda v, p: us.probe_pose_down(p[0], p[1], ph.skin_z(v, p[0], p[1])))(vols, c)
    ts = jnp.full((V,), 1.3)
    polars = jax.random.uniform(jax.random.PRNGKey(2), (V, cfg.n_lines, cfg.n_samples))
    batched = (vols, breaths, poses, ts, keys, polars)
    one = jax.tree.map(lambda x: x[0], batched)
    print(f"{'stage':10s} {'1 vol ms':>9s} {f'{V} vols ms':>10s} {'gain':>6s}  {'GFLOP (1)':>9s} {'MB (1)':>8s}")
    for name, f in stage_fns(cfg).items():
        f1, fv = jax.jit(f), jax.jit(jax.vmap(f))
        cost = f1.lower(*one).compile().cost_analysis()
        cost = cost[0] if isinstance(cost, list) else cost
        t1, tv = best_time(f1, one, a.repeats), best_time(fv, batched, a.repeats)
        print(f"{name:10s} {t1 * 1e3:9.3f} {tv * 1e3:10.3f} {t1 * V / tv:6.2f}  "
              f"{cost.get('flops', 0.0) / 1e9:9.3f} {cost.get('bytes accessed', 0.0) / 1e6:8.1f}", flush=True)


if __name__ == "__main__":
    main()
