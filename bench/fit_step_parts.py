"""Where a paper-model fit step spends its time (issue 8): the step taken apart, on one batch.

Not a test. The paper fit is at 16-23 % of the matmul ceiling (bench/NOTES.md); this says which
part of the step holds the rest. Each part runs ``--iters`` times in one compiled loop (the loop
carries a dependency, so XLA can neither hoist nor drop the work), on ``--batch`` random points
of [-1, 1]^3 with random targets:

- ``encode``: the positional encoding alone;
- ``forward``: encoding, the network and the loss;
- ``grad``: ``value_and_grad`` of the same loss (the parameters take a tiny SGD step so that
  every iteration depends on the last);
- ``step``: ``grad`` + optax Adam, the fit's update without its batch gathering;
- ``adam``: the Adam update alone, on a fixed gradient;
- ``grad_linear``: ``grad`` with every sine replaced by the identity (same gemms, no sine or
  cosine): ``grad - grad_linear`` is what the sines cost beyond their bytes;
- ``gemms``: only the 3 x depth matrix products of forward and backward (+ the heads), on fixed
  activations of the same shapes and dtype: the floor of cuBLAS at these shapes;
- ``fit_slice``: the real fit's slice step (``make_fit``, in-fan pixels, ``bench/fit_throughput``'s
  ``slicefan``) for reference, batch gathering and ``lax.cond`` included.

Prints ms per iteration, XLA's flops and bytes of one iteration, the kernels of the compiled
``step`` (fusions, custom calls: the gemms) and writes its optimised HLO (``--hlo``) to read which
elementwise ops XLA fused where.

    python bench/fit_step_parts.py                                   # paper model, GPU
    python bench/fit_step_parts.py --batch 2048 --width 64 --depth 3 --iters 5 --repeats 2 --frames 8 --px 32
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import optax  # noqa: E402

import common  # noqa: E402
from inrjax.inr.encoding import encoded_dim, positional_encoding  # noqa: E402
from inrjax.inr.losses import masked_loss  # noqa: E402
from inrjax.inr.siren import ModelConfig, flops_per_point, make_field  # noqa: E402

PARTS = ["encode", "forward", "grad", "step", "adam", "grad_linear", "gemms", "fit_slice"]


def linear_apply(params, points: jnp.ndarray, cfg: ModelConfig):
    """The field of :mod:`inrjax.inr.siren` with every sine replaced by the identity.

    Same parameters, same gemms and dtypes; written in plain jnp on the batch (the Flax module is
    per point and its sine is not a knob). ``points [B, 3] -> (intensity [B], logits [B, M])``.
    """
    dt = jnp.dtype(cfg.dtype)
    h = jax.vmap(lambda p: positional_encoding(p, cfg.num_freqs, cfg.include_input))(points)
    for i in range(cfg.depth):
        layer = params[f"SineLayer_{i}"]["Dense_0"]
        d = jnp.float32 if i == 0 else dt
        z = jnp.dot(h.astype(d), layer["kernel"].astype(d)) + layer["bias"].astype(d)
        h = z  # the identity where the model has sin(omega0 z)
    head = lambda name: jnp.dot(h.astype(dt), params[name]["kernel"].astype(dt)) + params[name]["bias"].astype(dt)  # noqa: E731
    return head("intensity_head")[:, 0].astype(jnp.float32), head("label_head").astype(jnp.float32)


def loop(body, iters: int):
    """``carry -> carry`` of ``iters`` bodies in one compiled fori loop."""
    return jax.jit(lambda carry: jax.lax.fori_loop(0, iters, lambda _, c: body(c), carry))


def sgd_nudge(params, grads):
    return jax.tree.map(lambda p, g: p - 1e-9 * g.astype(p.dtype), params, grads)


def build_parts(cfg: ModelConfig, batch: int, iters: int):
    """``{part: (looped, body, carry)}`` for every part but ``fit_slice``: ``looped`` runs ``iters``
    bodies in one compiled loop."""
    init, apply = make_field(cfg)
    params = init(jax.random.PRNGKey(0))
    points, it, lt, ones = common.random_training_batch(batch, cfg.num_classes)

    def loss_of(apply_fn):
        def loss(params, pts):
            ip, logits = apply_fn(params, pts)
            return masked_loss(ip, logits, it, lt, ones, ones)[0]
        return loss

    sine_loss = loss_of(apply)
    lin_loss = loss_of(lambda p, x: linear_apply(p, x, cfg))
    opt = optax.adam(1e-4)

    def encode(c):
        e = jax.vmap(lambda p: positional_encoding(p, cfg.num_freqs, cfg.include_input))(points + c)
        return c + 1e-12 * jnp.sum(e)

    def forward(c):
        return c + 1e-12 * sine_loss(params, points + c)

    def grad_with(loss):
        def body(ps):
            _, g = jax.value_and_grad(loss)(ps, points)
            return sgd_nudge(ps, g)
        return body

    def step(state):
        ps, os = state
        _, g = jax.value_and_grad(sine_loss)(ps, points)
        upd, os = opt.update(g, os, ps)
        return optax.apply_updates(ps, upd), os

    fixed_grads = jax.tree.map(lambda p: jnp.full_like(p, 1e-3), params)

    def adam(state):
        ps, os = state
        upd, os = opt.update(fixed_grads, os, ps)
        return optax.apply_updates(ps, upd), os

    dt = jnp.dtype(cfg.dtype)
    dims = [encoded_dim(cfg.num_freqs, cfg.include_input)] + [cfg.width] * cfg.depth
    acts = [jax.random.normal(jax.random.PRNGKey(10 + i), (batch, d), jnp.float32).astype(jnp.float32 if i == 0 else dt)
            for i, d in enumerate(dims)]
    heads = 1 + cfg.num_classes

    def gemms(ws):
        """Forward z = h W, backward dh = dz W^T and dW = h^T dz, per layer and for the heads, each
        product in the operands' dtype as the model's (f32 accumulation either way). Until
        2026-12-15 16:00 (the first GPU run) the products wrote float32: an upper bound."""
        out = []
        for i, w in enumerate(ws[:-1]):
            h, dz = acts[i], acts[i + 1]
            z = jnp.dot(h, w)
            dh = jnp.dot(dz, w.T)
            dw = jnp.dot(h.T, dz)
            out.append(w + (1e-12 * (dw + jnp.sum(z, dtype=jnp.float32) + jnp.sum(dh, dtype=jnp.float32))).astype(w.dtype))
        hw = ws[-1]
        zh = jnp.dot(acts[-1], hw)
        dhh = jnp.dot(zh, hw.T)
        dwh = jnp.dot(acts[-1].T, zh)
        out.append(hw + (1e-12 * (dwh + jnp.sum(dhh, dtype=jnp.float32))).astype(hw.dtype))
        return out

    ws = [jax.random.normal(jax.random.PRNGKey(30 + i), (a, b), jnp.float32).astype(jnp.float32 if i == 0 else dt)
          for i, (a, b) in enumerate(zip(dims[:-1], dims[1:]))]
    ws.append(jax.random.normal(jax.random.PRNGKey(40), (cfg.width, heads), jnp.float32).astype(dt))
    zero = jnp.zeros((), jnp.float32)
    bodies = {"encode": (encode, zero), "forward": (forward, zero), "grad": (grad_with(sine_loss), params),
              "step": (step, (params, opt.init(params))), "adam": (adam, (params, opt.init(params))),
              "grad_linear": (grad_with(lin_loss), params), "gemms": (gemms, ws)}
    return {k: (loop(b, iters), b, c) for k, (b, c) in bodies.items()}


def kernel_counts(hlo: str) -> dict[str, int]:
    """Top-level ops of an optimised HLO module that launch work: fusions, custom calls (cuBLAS)."""
    return {"fusions": len(re.findall(r"= \S+ fusion\(", hlo)),
            "custom_calls": len(re.findall(r"custom-call\(", hlo)),
            "sine_in_fusions": len(re.findall(r"\bsine\(", hlo)),
            "cosine_in_fusions": len(re.findall(r"\bcosine\(", hlo))}


def time_part(looped, body, carry, repeats: int, iters: int) -> dict:
    """ms per body, and XLA's cost of ONE body compiled alone (a loop's cost analysis counts its body
    once, not per trip). On a GPU the gemms are cuBLAS custom calls, which XLA's cost analysis does
    not count: read its flops and bytes as those of the elementwise ops around them."""
    cost = jax.jit(body).lower(carry).compile().cost_analysis()
    cost = cost[0] if isinstance(cost, (list, tuple)) else (cost or {})
    compiled = looped.lower(carry).compile()
    t0 = time.perf_counter()
    carry = common.block(compiled(carry))
    first = time.perf_counter() - t0
    dt, times = common.median_time(lambda: compiled(carry), repeats, warmup=0)  # carry is not donated
    return {"ms": 1e3 * dt / iters, "first_s": first, "spread": float((max(times) - min(times)) / dt),
            "xla_gflop": float(cost.get("flops", 0.0)) / 1e9,
            "xla_gbytes": float(cost.get("bytes accessed", 0.0)) / 1e9}, compiled


def fit_slice_ms(cfg: ModelConfig, frames: int, px: int, repeats: int) -> dict:
    from fit_throughput import throughput

    from inrjax.inr.data import make_fit_data

    sweep, _ = common.paper_sweep(frames, px)
    r = throughput(cfg, sweep, make_fit_data(sweep), "slicefan", 0, frames, repeats)
    return {"ms": r["step_ms"], "first_s": r["first_chunk_s"], "spread": r["spread"], "batch": r["batch"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--batch", type=int, default=43556, help="points per step (default: the 256^2 slice's fan)")
    ap.add_argument("--depth", type=int, default=6)
    ap.add_argument("--width", type=int, default=256)
    ap.add_argument("--freqs", type=int, default=10)
    ap.add_argument("--dtypes", default="bfloat16,float32", help="model compute dtypes (float32 runs under tf32)")
    ap.add_argument("--iters", type=int, default=50, help="iterations per compiled loop")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--parts", default=",".join(PARTS))
    ap.add_argument("--frames", type=int, default=32, help="fit_slice: frames of the tube sweep")
    ap.add_argument("--px", type=int, default=256, help="fit_slice: slice size")
    ap.add_argument("--hlo", help="write the compiled step's optimised HLO here (one file per dtype)")
    ap.add_argument("--json", help="write all results here")
    args = ap.parse_args()
    parts = args.parts.split(",")
    result = {**common.device_info(), "args": vars(args), "rows": []}
    for dtype in args.dtypes.split(","):
        cfg = ModelConfig(num_freqs=args.freqs, depth=args.depth, width=args.width, dtype=dtype)
        # float32 models use tf32 tensor cores, the precision a user of float32 gets on an H100
        jax.config.update("jax_default_matmul_precision", "tensorfloat32" if dtype == "float32" else None)
        flop = 3 * flops_per_point(cfg) * args.batch
        built = build_parts(cfg, args.batch, args.iters)
        for part in parts:
            if part == "fit_slice":
                r = fit_slice_ms(cfg, args.frames, args.px, args.repeats)
            else:
                r, compiled = time_part(*built[part], args.repeats, args.iters)
                if part == "step":
                    hlo = compiled.as_text()
                    r.update(kernel_counts(hlo))
                    if args.hlo:
                        Path(args.hlo).parent.mkdir(parents=True, exist_ok=True)
                        Path(f"{args.hlo}.{dtype}.txt").write_text(hlo)
            r.update(dtype=dtype, part=part)
            if part in ("grad", "step", "grad_linear", "gemms"):
                r["tflops_dense"] = flop / (r["ms"] / 1e3) / 1e12
            result["rows"].append(r)
            common.write_json(args.json, result)
            print(common.table([r], ["dtype", "part", "ms", "tflops_dense", "xla_gflop", "xla_gbytes",
                                     "first_s", "spread"]), flush=True)
    jax.config.update("jax_default_matmul_precision", None)
    print(f"\n== fit step parts, batch {args.batch}, PE L={args.freqs} + SIREN {args.depth}x{args.width}, on",
          result["device_kind"] or result["device"])
    print(common.table(result["rows"], ["dtype", "part", "ms", "tflops_dense", "xla_gflop", "xla_gbytes",
                                        "fusions", "custom_calls", "sine_in_fusions", "cosine_in_fusions"]))
    common.write_json(args.json, result)


if __name__ == "__main__":
    main()
