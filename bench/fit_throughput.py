"""Fit throughput of the paper model against the measured hardware ceilings, per matmul precision.

Not a test. Runs on whatever device JAX sees, all in one process:

1. ceilings: an ``N x N`` matmul per precision, a large device-to-device pass;
2. throughput of fwd + bwd + Adam, per precision and batch: samples/s, achieved TFLOP/s, fraction
   of that precision's measured matmul ceiling. Batches: ``slice`` (the paper: one ``px x px``
   slice, every pixel), ``slicefan`` (the same slice, only its in-fan pixels; same loss), and
   pixel batches of the given sizes;
3. accuracy after a fixed budget (label Dice, intensity PSNR on held-out slices of the tube
   sweep), against float32: a precision is kept if both stay within 1 %.

Precisions: ``float32`` / ``tensorfloat32`` / ``bfloat16`` / ``BF16_BF16_F32`` are values of
``jax_default_matmul_precision`` (f32 params and activations); ``model_bf16`` is the model's own
``ModelConfig(dtype="bfloat16")`` (bf16 operands and activations, f32 master weights).

    python bench/fit_throughput.py                                  # full size (GPU)
    python bench/fit_throughput.py --px 32 --batches 512 --chunk 5 --repeats 2 --matmul-n 512 \\
        --copy-mb 16 --acc-steps 40 --acc-batch 512 --acc-frames 12 --acc-px 24 --width 64 --depth 3

FLOPs per sample count the dense layers only, forward x 3 (forward, and the two matrix products
of the backward pass); sines, the encoding and Adam are excluded, so TFLOP/s is the matmul work
actually needed.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import jax  # noqa: E402
import numpy as np  # noqa: E402

import common  # noqa: E402
from inrjax.inr.siren import ModelConfig, flops_per_point  # noqa: E402
from inrjax.inr.train import Hyper, TrainConfig, make_fit  # noqa: E402

PRECISIONS = ["float32", "tensorfloat32", "bfloat16", "BF16_BF16_F32", "model_bf16"]


def setup(precision: str, model: ModelConfig) -> tuple[str, ModelConfig]:
    """Set the global matmul precision for ``precision``; return (ceiling key, model)."""
    if precision == "model_bf16":
        jax.config.update("jax_default_matmul_precision", None)
        return "bf16_operands", dataclasses.replace(model, dtype="bfloat16")
    jax.config.update("jax_default_matmul_precision", precision)
    return precision, model


def throughput(model: ModelConfig, sweep, data, kind: str, batch: int, chunk: int, repeats: int,
               micro: int = 1) -> dict:
    n, (h, w) = sweep.num_frames, sweep.image_shape
    if kind == "pixels":
        train = TrainConfig(batch="pixels", batch_size=batch, steps=chunk * (repeats + 1), steps_per_chunk=chunk,
                            micro_batches=micro)
        fit = make_fit(model, train, n, (h, w))
    else:  # one epoch per chunk
        train = TrainConfig(batch="slice", epochs=repeats + 1, steps_per_chunk=n, micro_batches=micro)
        fit = make_fit(model, train, n, (h, w), pixels_per_slice=int(data.num_pixels) if kind == "slicefan" else None)
    hyper = Hyper.from_config(train)
    state = jax.jit(fit.init)(jax.random.PRNGKey(0), data, hyper)
    run = jax.jit(fit.run_chunk, donate_argnums=0)
    state, m, first, times = common.time_chunks(run, state, (data, hyper), repeats)
    dt = float(np.median(times))
    steps = fit.steps_per_chunk
    samples = steps * fit.samples_per_step
    return {"kind": kind, "batch": fit.samples_per_step, "micro_batches": micro, "steps_per_chunk": steps, "first_chunk_s": first,
            "median_chunk_s": dt, "spread": float((max(times) - min(times)) / dt), "step_ms": 1e3 * dt / steps,
            "samples_per_s": samples / dt, "final_loss": float(m["loss"])}


def accuracy(model: ModelConfig, args, micro: int = 1) -> dict:
    """Held-out Dice / PSNR after ``acc_steps`` pixel-batch steps (cosine 1e-3 -> 1e-4)."""
    from inrjax.inr.data import make_fit_data
    from inrjax.inr.loop import run_fit
    from inrjax.metrics.holdout import evaluate_holdout

    sweep, _ = common.paper_sweep(args.acc_frames, args.acc_px)
    train_mask, held = common.holdout_split(sweep)
    data = make_fit_data(sweep, train_mask=train_mask)
    chunk = min(args.acc_steps, 500)
    train = TrainConfig(batch="pixels", batch_size=args.acc_batch, steps=args.acc_steps, steps_per_chunk=chunk,
                        lr=args.acc_lr, lr_final_factor=0.1, micro_batches=micro)
    fit = make_fit(model, train, sweep.num_frames, sweep.image_shape)
    t0 = time.perf_counter()
    state, hist = run_fit(fit, data, jax.random.PRNGKey(0), Hyper.from_config(train), progress=False)
    jax.block_until_ready(state.params)
    out = {"fit_s_incl_compile": time.perf_counter() - t0, "final_loss": hist[-1]["loss"]}
    out.update(evaluate_holdout(fit.apply, state, sweep, held))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--px", type=int, default=256, help="slice size (paper: 256 -> 65,536-pixel batch)")
    ap.add_argument("--frames", type=int, default=32, help="frames of the throughput sweep")
    ap.add_argument("--batches", default="16384,4096", help="pixel batch sizes besides the slice batches")
    ap.add_argument("--no-slice", action="store_true", help="skip the slice / slicefan batches")
    ap.add_argument("--kinds", default="slice,slicefan", help="which slice batches to time (slice, slicefan)")
    ap.add_argument("--chunk", type=int, default=50, help="pixel-batch steps per compiled scan")
    ap.add_argument("--repeats", type=int, default=3, help="timed chunks (after one warm-up)")
    ap.add_argument("--depth", type=int, default=6)
    ap.add_argument("--width", type=int, default=256)
    ap.add_argument("--freqs", type=int, default=10)
    ap.add_argument("--precisions", default=",".join(PRECISIONS))
    ap.add_argument("--matmul-n", type=int, default=8192)
    ap.add_argument("--copy-mb", type=int, default=2048)
    ap.add_argument("--acc-steps", type=int, default=2000, help="fixed budget of the accuracy fit (0: skip)")
    ap.add_argument("--acc-batch", type=int, default=16384)
    ap.add_argument("--acc-frames", type=int, default=48)
    ap.add_argument("--acc-px", type=int, default=128)
    # The 6 x 256 SIREN collapses to the class prior at lr 1e-3 on simulated sweeps (CPU,
    # 2026-12-14); a precision comparison needs a fit that learns.
    ap.add_argument("--acc-lr", type=float, default=1e-4, help="Adam lr of the accuracy fit")
    ap.add_argument("--micro", default="1", help="train.micro_batches values to time (e.g. 1,2,4,8,16)")
    ap.add_argument("--acc-micro", default="1", help="train.micro_batches values of the accuracy fit")
    ap.add_argument("--json", help="write all results here")
    args = ap.parse_args()
    precisions = args.precisions.split(",")
    base = ModelConfig(num_freqs=args.freqs, depth=args.depth, width=args.width)
    flop = 3 * flops_per_point(base)
    result = {**common.device_info(), "model": f"PE L={args.freqs} + SIREN {args.depth}x{args.width}",
              "gflop_per_sample_fwd_bwd": flop / 1e9, "args": vars(args)}

    ceil_keys = sorted({setup(p, base)[0] for p in precisions})
    jax.config.update("jax_default_matmul_precision", None)
    result["ceilings"] = common.measure_ceilings(args.matmul_n, args.copy_mb, ceil_keys)
    print("ceilings:", {k: round(v["tflops"], 1) for k, v in result["ceilings"]["matmul"].items()},
          "TFLOP/s; copy", round(result["ceilings"]["copy"]["gbps"]), "GB/s", flush=True)

    sweep, _ = common.paper_sweep(args.frames, args.px)
    from inrjax.inr.data import make_fit_data

    data = make_fit_data(sweep)
    kinds = ([] if args.no_slice else [(k, 0) for k in args.kinds.split(",") if k]) + [
        ("pixels", int(b)) for b in args.batches.split(",") if b]
    rows = []
    for p in precisions:
        ckey, model = setup(p, base)
        ceiling = result["ceilings"]["matmul"][ckey]["tflops"]
        for (kind, b), k in ((kb, int(k)) for kb in kinds for k in args.micro.split(",")):
            r = throughput(model, sweep, data, kind, b, args.chunk, args.repeats, k)
            # slicefan's samples are the in-fan pixels only; its FLOPs are real work all the same
            r.update(precision=p, achieved_tflops=r["samples_per_s"] * flop / 1e12)
            r["frac_of_ceiling"] = r["achieved_tflops"] / ceiling
            if kind.startswith("slice"):  # the paper schedule: 300 slices x 1000 epochs
                r["paper_fit_s_300x1000"] = 300 * 1000 * r["step_ms"] / 1e3
            rows.append(r)
            common.write_json(args.json, {**result, "throughput": rows})  # partial, in case of a kill
            print(common.table([r], ["precision", "kind", "batch", "micro_batches", "step_ms", "samples_per_s", "achieved_tflops",
                                     "frac_of_ceiling", "first_chunk_s", "spread"]), flush=True)
    result["throughput"] = rows

    acc = {}
    if args.acc_steps > 0:
        for p in precisions:
            _, model = setup(p, base)
            for k in (int(k) for k in args.acc_micro.split(",")):
                name = p if k == 1 else f"{p} micro {k}"
                acc[name] = accuracy(model, args, k)
                print("accuracy", name, {a: round(v, 4) for a, v in acc[name].items() if isinstance(v, float)},
                      flush=True)
        ref = acc.get("float32")
        for p, a in acc.items():
            if ref is not None:
                a["dice_rel_to_f32"] = a["holdout_dice"] / max(ref["holdout_dice"], 1e-9)
                a["psnr_rel_to_f32"] = a["holdout_psnr_db"] / max(ref["holdout_psnr_db"], 1e-9)
                a["keep"] = bool(a["dice_rel_to_f32"] >= 0.99 and a["psnr_rel_to_f32"] >= 0.99)
    result["accuracy"] = acc
    jax.config.update("jax_default_matmul_precision", None)

    print("\n== fit throughput:", result["model"], "on", result["device_kind"] or result["device"])
    print(common.table(rows, ["precision", "kind", "batch", "micro_batches", "step_ms", "samples_per_s", "achieved_tflops",
                              "frac_of_ceiling", "paper_fit_s_300x1000"]))
    if acc:
        print(common.table([{"precision": p, **a} for p, a in acc.items()],
                           ["precision", "holdout_dice", "holdout_psnr_db", "dice_rel_to_f32", "psnr_rel_to_f32",
                            "keep"]))
    common.write_json(args.json, result)


if __name__ == "__main__":
    main()
