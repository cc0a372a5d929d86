"""The fused Pallas SIREN (``inrjax.inr.fused_siren``) against XLA: one paper-model training step.

Not a test. For the paper model (``ModelConfig(dtype=...)``: PE L=10 + SIREN 6 x 256) on
``--batch`` random points of [-1, 1]^3 with random targets, one step is ``value_and_grad`` of the
paper's loss (intensity MSE + softmax cross-entropy, ``inrjax.inr.losses.masked_loss``) and an
``optax.adam(1e-4)`` update. ``--steps`` steps run in one compiled ``fori_loop`` (the parameters
carry, so nothing can be hoisted); the median of ``--repeats`` blocked runs gives ms/step. Rows:
the XLA path (``make_field``) and the fused path (``make_fused_apply``) for every
``--block-rows`` x ``--num-warps`` x ``--block-k``; each fused row also gives the largest
difference of its forward (intensity and logits) from XLA's on the same params and points. A
fused variant that Triton cannot compile (e.g. out of shared memory or registers) is reported
as an error row and the sweep goes on. float32 models run under
``jax_default_matmul_precision=tensorfloat32`` as in ``bench/fit_step_parts.py`` (the Triton
kernels' float32 dots are TF32 at default precision as well).

    python bench/fit_fused.py --json $OUT/fit_fused.json          # GPU: paper model, full sweep
    python bench/fit_fused.py --batch 512 --steps 2 --repeats 1 --block-rows 64 --num-warps 4
                                                                   # CPU smoke (interpret mode)

On a CPU the kernels run in Pallas' interpreter: the smoke checks that everything traces,
compiles, runs and agrees; its timings mean nothing.
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import optax  # noqa: E402

import common  # noqa: E402
from inrjax.inr.fused_apply import make_fused_apply  # noqa: E402
from inrjax.inr.losses import masked_loss  # noqa: E402
from inrjax.inr.siren import ModelConfig, flops_per_point, make_field  # noqa: E402


def _ints(s: str) -> list[int]:
    return [int(v) for v in s.split(",") if v]


def make_run(apply, batch_data, steps: int):
    """``run(params, opt_state) -> (params, opt_state, loss)``: ``steps`` Adam steps in one loop."""
    pts, it, lt, ones = batch_data
    opt = optax.adam(1e-4)

    def loss(params):
        ip, logits = apply(params, pts)
        return masked_loss(ip, logits, it, lt, ones, ones)[0]

    def step(_, carry):
        params, os, _ = carry
        value, g = jax.value_and_grad(loss)(params)
        upd, os = opt.update(g, os, params)
        return optax.apply_updates(params, upd), os, value

    @jax.jit
    def run(params, os):
        return jax.lax.fori_loop(0, steps, step, (params, os, jnp.zeros((), jnp.float32)))

    return run, opt


def time_variant(apply, params, batch_data, steps: int, repeats: int) -> dict:
    run, opt = make_run(apply, batch_data, steps)
    os = opt.init(params)
    t0 = time.perf_counter()
    compiled = run.lower(params, os).compile()
    out = common.block(compiled(params, os))
    first = time.perf_counter() - t0
    dt, times = common.median_time(lambda: compiled(params, os), repeats, warmup=0)
    return {"ms": 1e3 * dt / steps, "first_s": first, "spread": float((max(times) - min(times)) / dt),
            "loss_after": float(out[2])}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--batch", type=int, default=43556, help="points per step (default: the 256^2 slice's fan)")
    ap.add_argument("--steps", type=int, default=50, help="steps per compiled loop")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--dtypes", default="bfloat16,float32")
    ap.add_argument("--block-rows", default="64,128", help="fused: rows per kernel block (powers of two)")
    ap.add_argument("--num-warps", default="4,8", help="fused: Triton warps per block")
    ap.add_argument("--block-k", default="64", help="fused: contraction chunk in the kernels (powers of two)")
    ap.add_argument("--num-stages", type=int, default=2, help="fused: Triton pipelining stages")
    ap.add_argument("--no-xla", action="store_true", help="skip the XLA baseline rows")
    ap.add_argument("--json", help="write all rows here")
    args = ap.parse_args()
    result = {**common.device_info(), "args": vars(args), "rows": []}
    cols = ["dtype", "path", "block_rows", "num_warps", "block_k", "ms", "tflops_dense", "max_abs_diff_fwd",
            "first_s", "spread", "error"]
    batch_data = common.random_training_batch(args.batch, ModelConfig().num_classes)
    pts = batch_data[0]
    for dtype in args.dtypes.split(","):
        cfg = ModelConfig(dtype=dtype)
        jax.config.update("jax_default_matmul_precision", "tensorfloat32" if dtype == "float32" else None)
        flop = 3 * flops_per_point(cfg) * args.batch
        init, xla_apply = make_field(cfg)
        params = init(jax.random.PRNGKey(0))
        ref = common.block(jax.jit(xla_apply)(params, pts))
        variants = [("xla", None)] if not args.no_xla else []
        variants += [("fused", v) for v in itertools.product(_ints(args.block_rows), _ints(args.num_warps),
                                                             _ints(args.block_k))]
        for path, v in variants:
            row = {"dtype": dtype, "path": path}
            if v is None:
                apply = xla_apply
            else:
                br, nw, bk = v
                row.update(block_rows=br, num_warps=nw, block_k=bk)
                apply = make_fused_apply(cfg, block_rows=br, num_warps=nw, block_k=bk, num_stages=args.num_stages)
            try:
                if v is not None:
                    got = common.block(jax.jit(apply)(params, pts))
                    row["max_abs_diff_fwd"] = max(float(jnp.abs(a - b).max()) for a, b in zip(got, ref))
                row.update(time_variant(apply, params, batch_data, args.steps, args.repeats))
                row["tflops_dense"] = flop / (row["ms"] / 1e3) / 1e12
            except Exception as e:  # a variant Triton rejects must not end the sweep
                row["error"] = f"{type(e).__name__}: {str(e).splitlines()[0][:200] if str(e) else ''}"
            result["rows"].append(row)
            common.write_json(args.json, result)
            print(common.table([row], cols), flush=True)
    jax.config.update("jax_default_matmul_precision", None)
    print(f"\n== fit step, XLA vs fused Pallas SIREN, batch {args.batch}, PE L=10 + SIREN 6x256, {args.steps} steps"
          f" a loop, on {result['device_kind'] or result['device']} (jax {result['jax']})")
    print(common.table(result["rows"], cols))
    common.write_json(args.json, result)


if __name__ == "__main__":
    main()
