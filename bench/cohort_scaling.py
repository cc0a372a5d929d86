"""Cohort scaling: V volunteers vmapped in one program vs the same V fitted one after another.

Not a test. For each batch size and V in ``--volunteers``: the V tube sweeps (different start
positions and breathing) are stacked (``stack_fit_data``) and fitted with
``run_fit(..., cohort=True)``; the same V are fitted one after another with ``run_fit`` on each.
Both are timed after a warm-up run of one chunk, so the compile is out of the numbers (it is
reported apart). Throughput is samples/s summed over volunteers.

    python bench/cohort_scaling.py                                  # full size (GPU)
    python bench/cohort_scaling.py --volunteers 1,2 --batches 256 --steps 20 --chunk 10 --frames 6 --px 20 \\
        --width 32 --depth 2
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

import common  # noqa: E402
from inrjax.inr import train as train_lib  # noqa: E402
from inrjax.inr.data import make_fit_data, stack_fit_data  # noqa: E402
from inrjax.inr.loop import run_fit  # noqa: E402
from inrjax.inr.siren import ModelConfig  # noqa: E402
from inrjax.inr.train import Hyper, TrainConfig, make_fit  # noqa: E402


def timed(f):
    t0 = time.perf_counter()
    out = f()
    jax.block_until_ready(out[0].params)
    return time.perf_counter() - t0, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--volunteers", default="1,2,4,8,16")
    ap.add_argument("--batches", default="65536,4096", help="pixels per step per volunteer")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--chunk", type=int, default=50)
    ap.add_argument("--frames", type=int, default=32)
    ap.add_argument("--px", type=int, default=128)
    ap.add_argument("--depth", type=int, default=6)
    ap.add_argument("--width", type=int, default=256)
    ap.add_argument("--freqs", type=int, default=10)
    ap.add_argument("--precision", default="tensorfloat32", help="jax_default_matmul_precision")
    ap.add_argument("--sequential-max", type=int, default=16, help="largest V also fitted one after another")
    ap.add_argument("--json")
    args = ap.parse_args()
    jax.config.update("jax_default_matmul_precision", args.precision)
    model = ModelConfig(num_freqs=args.freqs, depth=args.depth, width=args.width)
    vs = [int(v) for v in args.volunteers.split(",")]
    sweeps = [common.paper_sweep(args.frames, args.px, start_y_mm=3.0 * v, breathing_mm=float(v % 3))[0]
              for v in range(max(vs))]
    datas = [make_fit_data(s) for s in sweeps]
    shape = sweeps[0].image_shape
    rows = []
    for b in (int(x) for x in args.batches.split(",")):
        train = TrainConfig(batch="pixels", batch_size=b, steps=args.steps, steps_per_chunk=args.chunk)
        fit = make_fit(model, train, args.frames, shape)
        hyper = Hyper.from_config(train)
        # sequential: one compile shared by every volunteer (same shapes)
        warm_s, _ = timed(lambda: run_fit(fit, datas[0], jax.random.PRNGKey(0), hyper, progress=False,
                                          stop_after_chunks=1))
        seq_one = None
        for v in vs:
            row = {"batch": b, "volunteers": v, "samples": v * args.steps * b}
            keys = jnp.stack([jax.random.fold_in(jax.random.PRNGKey(0), i) for i in range(v)])
            cohort = stack_fit_data(datas[:v])
            hv = jax.tree.map(lambda x: jnp.broadcast_to(x, (v,)), hyper)
            before = train_lib.TRACE_COUNT["run_chunk"]
            row["cohort_compile_s"], _ = timed(lambda: run_fit(fit, cohort, keys, hv, cohort=True, progress=False,
                                                               stop_after_chunks=1))
            row["cohort_s"], _ = timed(lambda: run_fit(fit, cohort, keys, hv, cohort=True, progress=False))
            row["traces"] = train_lib.TRACE_COUNT["run_chunk"] - before
            if v <= args.sequential_max:
                t0 = time.perf_counter()
                for i in range(v):
                    st, _ = run_fit(fit, datas[i], keys[i], hyper, progress=False)
                    jax.block_until_ready(st.params)
                row["sequential_s"] = time.perf_counter() - t0
                seq_one = row["sequential_s"] / v if v == 1 else seq_one
            elif seq_one is not None:  # extrapolated from V=1 (marked)
                row["sequential_s_est_from_v1"] = seq_one * v
            seq = row.get("sequential_s", row.get("sequential_s_est_from_v1"))
            row["cohort_samples_per_s"] = row["samples"] / row["cohort_s"]
            if seq:
                row["speedup"] = seq / row["cohort_s"]
            row["single_compile_s"] = warm_s
            rows.append(row)
            common.write_json(args.json, {**common.device_info(), "args": vars(args), "rows": rows})
            print(common.table([row], ["batch", "volunteers", "cohort_s", "sequential_s", "speedup",
                                       "cohort_samples_per_s", "cohort_compile_s", "traces"]), flush=True)
    jax.config.update("jax_default_matmul_precision", None)
    print(f"\n== cohort scaling, {args.steps} steps, precision {args.precision}, on "
          f"{common.device_info()['device_kind'] or jax.devices()[0]}")
    print(common.table(rows, ["batch", "volunteers", "cohort_s", "sequential_s", "speedup", "cohort_samples_per_s",
                              "cohort_compile_s"]))
    common.write_json(args.json, {**common.device_info(), "args": vars(args), "rows": rows})


if __name__ == "__main__":
    main()
