"""Simulated seconds per wall second of the closed robotic-ultrasound loop (issue 4).

    python bench/sim_throughput.py --frames 600 --px 128 --volunteers 1 [8 32]

One volunteer on CPU; several volunteers are ``jit(vmap(rollout))`` over random
volunteers (the GPU case). Prints compile time, run time and sim-s / wall-s.
Target: a 60 s free-breathing sweep in < 60 s on the CPU, 8 volunteers in < 10 s on an H100.
"""

from __future__ import annotations

import argparse
import json
import time

import jax
import jax.numpy as jnp

from sim import breathing as br
from sim import phantom as ph
from sim import rollout as ro
from sim import ultrasound as us


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=600)
    ap.add_argument("--px", type=int, default=128)
    ap.add_argument("--volunteers", type=int, nargs="+", default=[1])
    a = ap.parse_args()
    cfg = ro.RolloutConfig(
        n_frames=a.frames,
        ultrasound=us.UltrasoundConfig(width_px=a.px, height_px=a.px, n_lines=a.px // 2, n_samples=2 * a.px),
    )
    robot = ro.rb.load_model(probe_radius_mm=cfg.ultrasound.radius_mm)
    rollout = ro.make_rollout(cfg, robot)
    preset = ph.v1()
    results = []
    for nv in a.volunteers:
        keys = jax.random.split(jax.random.PRNGKey(0), nv)
        vols = jax.vmap(lambda k: ph.sample_volunteer(jax.random.fold_in(k, 0), preset.anatomy))(keys)
        breaths = jax.vmap(lambda k: br.sample_breathing(jax.random.fold_in(k, 1), preset.breathing))(keys)
        f = jax.jit(jax.vmap(rollout))
        t = time.perf_counter()
        c = f.lower(keys, vols, breaths).compile()
        t_compile = time.perf_counter() - t
        t = time.perf_counter()
        jax.block_until_ready(c(keys, vols, breaths).t_s)
        wall = time.perf_counter() - t
        sim_s = a.frames / cfg.frame_rate_hz
        results.append(dict(volunteers=nv, frames=a.frames, px=a.px, device=str(jax.devices()[0]),
                            compile_s=round(t_compile, 1), wall_s=round(wall, 2),
                            sim_s_per_wall_s=round(nv * sim_s / wall, 2)))
        print(json.dumps(results[-1]), flush=True)


if __name__ == "__main__":
    main()
