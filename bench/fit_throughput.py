"""Fit throughput of the paper model: samples/s and achieved TFLOP/s of fwd+bwd+Adam.

Not a test. Runs on whatever device JAX sees:

    python bench/fit_throughput.py                      # paper model, batch 65536 (one 256x256 slice)
    python bench/fit_throughput.py --batch 4096 --chunk 20 --repeats 3   # a CPU-sized run

FLOPs per sample count the dense layers only, forward x 3 (forward, and the two
matrix products of the backward pass); sines, the encoding and Adam are excluded,
so the TFLOP/s figure is the matmul work actually needed.
"""

from __future__ import annotations

import argparse
import json
import time

import jax
import jax.numpy as jnp
import numpy as np

from inrjax.data.synthetic import default_geometry, tube_sweep
from inrjax.inr.data import make_fit_data
from inrjax.inr.siren import ModelConfig, flops_per_point
from inrjax.inr.train import Hyper, TrainConfig, make_fit


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--batch", type=int, default=65536, help="pixels per step")
    ap.add_argument("--chunk", type=int, default=50, help="steps per compiled scan")
    ap.add_argument("--repeats", type=int, default=5, help="timed chunks (after one warm-up)")
    ap.add_argument("--depth", type=int, default=6)
    ap.add_argument("--width", type=int, default=256)
    ap.add_argument("--freqs", type=int, default=10)
    ap.add_argument("--precision", default="default", choices=["default", "float32", "tensorfloat32", "bfloat16"],
                    help="jax_default_matmul_precision")
    ap.add_argument("--json", help="also write the result here")
    args = ap.parse_args()
    if args.precision != "default":
        jax.config.update("jax_default_matmul_precision", args.precision)

    model = ModelConfig(num_freqs=args.freqs, depth=args.depth, width=args.width)
    train = TrainConfig(batch="pixels", batch_size=args.batch, steps=args.chunk * (args.repeats + 1),
                        steps_per_chunk=args.chunk)
    sweep, _ = tube_sweep(num_frames=32, geometry=default_geometry(128, 128))
    data = make_fit_data(sweep)
    fit = make_fit(model, train, sweep.num_frames, sweep.image_shape)
    hyper = Hyper.from_config(train)
    state = jax.jit(fit.init)(jax.random.PRNGKey(0), data, hyper)
    chunk = jax.jit(fit.run_chunk, donate_argnums=0)
    t0 = time.perf_counter()
    state, m = chunk(state, data, hyper)
    jax.block_until_ready(m)
    compile_s = time.perf_counter() - t0
    times = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        state, m = chunk(state, data, hyper)
        jax.block_until_ready(m)
        times.append(time.perf_counter() - t0)
    dt = float(np.median(times))
    samples_per_s = args.chunk * args.batch / dt
    flop = 3 * flops_per_point(model)
    result = {
        "device": str(jax.devices()[0]), "backend": jax.default_backend(), "precision": args.precision,
        "model": f"PE L={args.freqs} + SIREN {args.depth}x{args.width}", "batch": args.batch,
        "steps_per_chunk": args.chunk, "first_chunk_s_incl_compile": compile_s, "median_chunk_s": dt,
        "samples_per_s": samples_per_s, "gflop_per_sample_fwd_bwd": flop / 1e9,
        "achieved_tflops": samples_per_s * flop / 1e12, "final_loss": float(m["loss"]),
        "paper_epoch_s_300x256x256": 300 * 256 * 256 / samples_per_s,
    }
    for k, v in result.items():
        print(f"{k:>28}: {v:.4g}" if isinstance(v, float) else f"{k:>28}: {v}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)


if __name__ == "__main__":
    main()
