"""Time to quality: fit wall time until the analytic tube's radius is within 0.5 mm.

Not a test. Quality is measured as the pipeline measures it (``inrjax.app.run.run``): the
field's foreground probability on a 1 mm grid over the trained region, zeroed outside coverage,
per-slice equivalent radius (``equivalent_radius_mm``), mean against the true 10 mm; plus
held-out Dice/PSNR (``evaluate_holdout``). After every compiled chunk the fit is checked; the
reported time sums only the chunks' device time (blocked), not the checks, and excludes the
first chunk's compile (reported separately).

Presets (``--presets``):
  paper       PE L=10 + SIREN 6x256, one slice (all pixels) per step, Adam 1e-3 constant
  paperfan    the same, only the in-fan pixels of the slice (same loss, 2/3 of the work)
  px16k       paper model, 16,384 random pixels per step, cosine 1e-3 -> 1e-4 over --px-steps
  px16k_bf16  px16k with ModelConfig(dtype="bfloat16")
  fast16k     the `fast` model (PE L=6 + SIREN 3x128), 16,384 pixels per step, cosine

    python bench/time_to_quality.py                                   # full size (GPU)
    python bench/time_to_quality.py --frames 12 --px 32 --presets fast16k --px-steps 60 --chunk 20 \\
        --batch 1024 --max-s 60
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
from inrjax.inr.data import make_fit_data  # noqa: E402
from inrjax.inr.loop import compiled  # noqa: E402
from inrjax.inr.siren import ModelConfig  # noqa: E402
from inrjax.inr.train import Hyper, TrainConfig, make_fit  # noqa: E402

PAPER = ModelConfig()
FAST = ModelConfig(num_freqs=6, depth=3, width=128)


def preset(name: str, args, num_slots: int):
    """``(model, train, slice_fan_only)``."""
    px = dict(batch="pixels", batch_size=args.batch, steps=args.px_steps, steps_per_chunk=args.chunk,
              lr_final_factor=0.1, lr=args.lr)
    if name in ("paper", "paperfan"):
        return PAPER, TrainConfig(batch="slice", epochs=args.paper_epochs, steps_per_chunk=num_slots,
                                  lr=args.lr), name == "paperfan"
    if name == "px16k":
        return PAPER, TrainConfig(**px), False
    if name == "px16k_bf16":
        return dataclasses.replace(PAPER, dtype="bfloat16"), TrainConfig(**px), False
    if name == "fast16k":
        return FAST, TrainConfig(**px), False
    raise ValueError(name)


def run(name: str, args, sweep, train_mask, held) -> dict:
    from inrjax.metrics.holdout import evaluate_holdout

    print(f"  {name:10s} building and compiling", flush=True)  # a stall shows where it is
    data = make_fit_data(sweep, train_mask=train_mask)
    model, train, fan_only = preset(name, args, sweep.num_frames)
    fit = make_fit(model, train, sweep.num_frames, sweep.image_shape,
                   pixels_per_slice=int(data.num_pixels) if fan_only else None)
    hyper = Hyper.from_config(train)
    init, chunk = compiled(fit, cohort=False)
    state = init(jax.random.PRNGKey(0), data, hyper)
    fit_s, compile_s, reached, q = 0.0, 0.0, None, {}
    for c in range(fit.num_chunks):
        t0 = time.perf_counter()
        state, m = chunk(state, data, hyper)
        common.block(m)
        dt = time.perf_counter() - t0
        if c == 0:  # the compile: time one more identical-shape chunk would take is unknown; report it apart
            compile_s = dt
            t0 = time.perf_counter()
            common.block(chunk(jax.tree.map(lambda x: x.copy(), state), data, hyper)[1])
            dt = time.perf_counter() - t0  # a steady chunk's time, standing in for chunk 0's
        fit_s += dt
        q = common.radius_error_mm(fit.apply, state, sweep, train_mask)
        steps = (c + 1) * fit.steps_per_chunk
        print(f"  {name:10s} chunk {c + 1:4d} steps {steps:7d} fit {fit_s:7.2f} s  radius err "
              f"{q['radius_error_mm']:.3f} mm  loss {float(m['loss']):.4f}", flush=True)
        if q["radius_error_mm"] < args.target_mm:
            reached = {"steps": steps, "fit_s": fit_s}
            break
        if fit_s > args.max_s:
            break
    out = {"preset": name, "model": f"L={model.num_freqs} {model.depth}x{model.width} {model.dtype}",
           "batch": fit.samples_per_step, "compile_s_first_chunk": compile_s, "fit_s": fit_s,
           "reached": reached is not None, "time_to_quality_s": reached["fit_s"] if reached else None,
           "steps": reached["steps"] if reached else None, **q}
    held = held & (np.cumsum(held) <= args.holdout_frames)
    print(f"  {name:10s} held-out evaluation on {int(held.sum())} frames", flush=True)
    out.update(evaluate_holdout(fit.apply, state, sweep, held))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=300, help="frames of the tube sweep (paper: ~300)")
    ap.add_argument("--px", type=int, default=256)
    ap.add_argument("--presets", default="paperfan,paper,px16k,px16k_bf16,fast16k")
    ap.add_argument("--batch", type=int, default=16384)
    ap.add_argument("--px-steps", type=int, default=3000)
    ap.add_argument("--chunk", type=int, default=100, help="pixel-batch steps between quality checks")
    ap.add_argument("--paper-epochs", type=int, default=1000)
    # lr 1e-3 (the paper's) leaves the 6 x 256 SIREN at the class prior on simulated sweeps
    # (CPU, 2026-12-14); 1e-4 trains it. FAST (3 x 128) trains at either.
    ap.add_argument("--lr", type=float, default=1e-4, help="Adam lr of every preset")
    ap.add_argument("--target-mm", type=float, default=0.5)
    ap.add_argument("--max-s", type=float, default=60.0, help="give a preset up after this much fit time")
    ap.add_argument("--holdout-frames", type=int, default=8, help="held-out frames evaluated after each preset")
    ap.add_argument("--json")
    args = ap.parse_args()
    sweep, _ = common.paper_sweep(args.frames, args.px)
    train_mask, held = common.holdout_split(sweep)
    rows = []
    for n in args.presets.split(","):  # results written after each preset: a killed run keeps them
        rows.append(run(n, args, sweep, train_mask, held))
        common.write_json(args.json, {**common.device_info(), "args": vars(args), "rows": rows})
    print(f"\n== time to radius within {args.target_mm} mm, tube sweep {args.frames} x {args.px}^2, "
          f"on {common.device_info()['device_kind'] or jax.devices()[0]}")
    print(common.table(rows, ["preset", "model", "batch", "reached", "time_to_quality_s", "steps", "radius_error_mm",
                              "holdout_dice", "holdout_psnr_db", "compile_s_first_chunk"]))
    common.write_json(args.json, {**common.device_info(), "args": vars(args), "rows": rows})


if __name__ == "__main__":
    main()
