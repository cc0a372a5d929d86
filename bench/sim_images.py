"""Throughput of B-mode image + label simulation (benchmark, not a test).

Frames/s at 256 x 256 (defaults of sim.imaging.ultrasound.UltrasoundConfig: 128 lines x 384
samples) for one volunteer (a scan of frames along the aorta) and vmapped over 8
volunteers, on whatever device JAX sees. Target (issue 3): >= 100 frames/s on an H100 for
one volunteer, near-linear gain over 8.

    python bench/sim_images.py [--frames 32] [--repeats 3] [--save /tmp/sim_frames]
"""

from __future__ import annotations

import argparse
import functools
import time

import jax
import jax.numpy as jnp
import numpy as np

from sim import breathing as br
from sim.anatomy import phantom_sample as ps
from sim.anatomy import presets
from sim.imaging import ultrasound as us


def sweep_fn(cfg: us.UltrasoundConfig, n: int):
    """``(vol, breath, key) -> (images [n, H, W], labels [n, H, W])`` along the aorta at 10 Hz."""
    frame = functools.partial(us.simulate_frame, cfg=cfg)

    def sweep(vol, breath, key):
        c = vol.aorta_centreline(n)
        poses = jax.vmap(lambda p: us.probe_pose_down(p[0], p[1], vol.skin_z(p[0], p[1])))(c)
        t = jnp.arange(n) * 0.1
        keys = jax.random.split(key, n)
        return jax.lax.map(lambda a: frame(vol, breath, *a), (poses, t, keys))

    return sweep


def timeit(f, *args, repeats: int) -> float:
    jax.block_until_ready(f(*args))  # compile + warm up
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(f(*args))
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=32)
    ap.add_argument("--volunteers", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--save", default="")
    ap.add_argument("--sdf-segments", type=int, default=0, help="UltrasoundConfig.sdf_segments (0 = all)")
    a = ap.parse_args()
    cfg = us.UltrasoundConfig(width_px=a.size, height_px=a.size, sdf_segments=a.sdf_segments)
    print(f"device: {jax.devices()[0]}  image {a.size}x{a.size}, {cfg.n_lines} lines x {cfg.n_samples} samples, "
          f"sdf segments {cfg.sdf_segments or 'all'}")
    vol, breath = presets.v1().build()
    sweep = jax.jit(sweep_fn(cfg, a.frames))
    key = jax.random.PRNGKey(0)
    dt = timeit(sweep, vol, breath, key, repeats=a.repeats)
    print(f"1 volunteer : {a.frames / dt:8.1f} frames/s ({a.frames} frames in {dt:.3f} s)")

    V = a.volunteers
    keys = jax.random.split(jax.random.PRNGKey(1), V)
    vols = jax.vmap(ps.sample_volunteer, in_axes=(0, None))(keys, presets.v1().anatomy)
    breaths = jax.vmap(br.sample_breathing, in_axes=(0, None))(keys, presets.v1().breathing)
    vsweep = jax.jit(jax.vmap(sweep_fn(cfg, a.frames)))
    dtv = timeit(vsweep, vols, breaths, keys, repeats=a.repeats)
    print(f"{V} volunteers: {V * a.frames / dtv:8.1f} frames/s ({V * a.frames} frames in {dtv:.3f} s), "
          f"gain x{dt * V / dtv:.2f} of ideal x{V}")
    if a.save:
        import pathlib

        import matplotlib.pyplot as plt

        out = pathlib.Path(a.save)
        out.mkdir(parents=True, exist_ok=True)
        imgs, labs = sweep(vol, breath, key)
        for i in range(0, a.frames, max(1, a.frames // 4)):
            plt.imsave(out / f"bench_{i:03d}.png", np.asarray(imgs[i]), cmap="gray", vmin=0, vmax=1)
        print(f"saved frames to {out}")


if __name__ == "__main__":
    main()
