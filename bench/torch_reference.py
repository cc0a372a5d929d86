"""PyTorch reference of the IDENTICAL fit step, timed against JAX in the same process, same card.

Not a test; torch is a benchmark-only dependency (not in the package's deps).

Same model: positional encoding (input, then sin of all axes per frequency, then cos; L=10),
SIREN 6 x 256 with Sitzmann's init (first layer U(-1/n, 1/n), later U(+-sqrt(6/n)/omega0), biases
U(+-1/sqrt(n))), omega0 = 30, intensity and label heads; same loss (masked MSE + cross-entropy);
same optimiser (Adam b1 0.9, b2 0.999, eps 1e-8, lr 1e-3); same batch (``--batch`` random pixels of
the tube sweep, gathered on the device each step, as the JAX pixel batch). Variants: eager and
``torch.compile`` of the whole step (forward, backward and Adam).

Precision is matched per row: ``float32`` (torch: no TF32; JAX: ``jax_default_matmul_precision``
float32) and ``tensorfloat32`` (torch: ``set_float32_matmul_precision("high")``; JAX:
tensorfloat32). ``bf16`` compares torch autocast(bfloat16) with ``ModelConfig(dtype="bfloat16")``.

    python bench/torch_reference.py                          # full size
    python bench/torch_reference.py --batch 512 --px 24 --frames 8 --steps 5 --repeats 2 --width 32 --depth 2
"""

from __future__ import annotations

import os

os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")  # share the card with torch

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
import torch  # noqa: E402

import common  # noqa: E402
from inrjax.inr.siren import ModelConfig, flops_per_point  # noqa: E402


class Field(torch.nn.Module):
    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.cfg = cfg
        d_in = 3 * (2 * cfg.num_freqs + int(cfg.include_input))
        self.register_buffer("freqs", (2.0 ** torch.arange(cfg.num_freqs)) * math.pi)
        dims = [d_in] + [cfg.width] * cfg.depth
        self.layers = torch.nn.ModuleList()
        for i, (a, b) in enumerate(zip(dims[:-1], dims[1:])):
            lin = torch.nn.Linear(a, b)
            omega = cfg.omega0 if i == 0 else cfg.hidden_omega0
            bound = 1.0 / a if i == 0 else math.sqrt(6.0 / a) / omega
            with torch.no_grad():
                lin.weight.uniform_(-bound, bound)
                lin.bias.uniform_(-1.0 / math.sqrt(a), 1.0 / math.sqrt(a))
            self.layers.append(lin)
        hb = math.sqrt(6.0 / cfg.width) / cfg.hidden_omega0
        self.intensity_head = torch.nn.Linear(cfg.width, 1)
        self.label_head = torch.nn.Linear(cfg.width, cfg.num_classes)
        for head in (self.intensity_head, self.label_head):
            with torch.no_grad():
                head.weight.uniform_(-hb, hb)
                head.bias.zero_()  # flax Dense's default bias init

    def forward(self, p):  # p [B, 3]
        angles = (p[:, None, :] * self.freqs[None, :, None]).reshape(p.shape[0], -1)  # frequency-major
        h = torch.cat([p, torch.sin(angles), torch.cos(angles)], -1)
        for i, lin in enumerate(self.layers):
            omega = self.cfg.omega0 if i == 0 else self.cfg.hidden_omega0
            h = torch.sin(omega * lin(h))
        return self.intensity_head(h)[:, 0], self.label_head(h)


def make_step(model, opt, data, batch: int, autocast: bool):
    frames, labels, W_T_I, slices, pixels, semw, center, half, w = data

    def step():
        i = slices[torch.randint(0, slices.numel(), (batch,), device=frames.device)]
        j = pixels[torch.randint(0, pixels.numel(), (batch,), device=frames.device)]
        v, u = j // w, j % w
        T = W_T_I[i]
        world = T[:, :3, 0] * u[:, None] + T[:, :3, 1] * v[:, None] + T[:, :3, 3]
        p = (world - center) / half
        it, lt, sw = frames[i, v, u], labels[i, v, u], semw[i]
        with torch.autocast(frames.device.type, dtype=torch.bfloat16, enabled=autocast):
            ip, logits = model(p)
        mse = ((ip.float() - it) ** 2).mean()
        ce = torch.nn.functional.cross_entropy(logits.float(), lt, reduction="none")
        ce = (sw * ce).sum() / torch.clamp(sw.sum(), min=1.0)
        loss = mse + ce
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        return loss.detach()

    return step


def check_identical(cfg: ModelConfig, dev) -> float:
    """Copy a JAX init into the torch model; ``|out_torch - out_jax| / |out_jax|`` at random points
    in float32 (must be ~1e-6: the same function, not just the same shapes)."""
    import jax

    from inrjax.inr.siren import make_field

    init, apply = make_field(cfg)
    params = jax.device_get(init(jax.random.PRNGKey(1)))
    p = np.random.default_rng(0).uniform(-1, 1, (1024, 3)).astype(np.float32)
    with jax.default_matmul_precision("float32"):
        ji, jl = (np.asarray(x, np.float64) for x in jax.jit(apply)(params, p))
    model = Field(cfg).to(dev)
    with torch.no_grad():
        for i, lin in enumerate(model.layers):
            lin.weight.copy_(torch.as_tensor(np.array(params[f"SineLayer_{i}"]["Dense_0"]["kernel"]).T))
            lin.bias.copy_(torch.as_tensor(np.array(params[f"SineLayer_{i}"]["Dense_0"]["bias"])))
        for name in ("intensity_head", "label_head"):
            getattr(model, name).weight.copy_(torch.as_tensor(np.array(params[name]["kernel"]).T))
            getattr(model, name).bias.copy_(torch.as_tensor(np.array(params[name]["bias"])))
        torch.set_float32_matmul_precision("highest")
        ti, tl = (x.double().cpu().numpy() for x in model(torch.as_tensor(p, device=dev)))
    a, b = np.concatenate([ji[:, None], jl], 1), np.concatenate([ti[:, None], tl], 1)
    return float(np.linalg.norm(a - b) / np.linalg.norm(a))


def sync(dev):
    if dev.type == "cuda":
        torch.cuda.synchronize()


def time_torch(step, steps: int, repeats: int, dev) -> tuple[float, float, float]:
    """``(first_call_s, median seconds per step, spread)`` over ``repeats`` runs of ``steps`` steps."""
    t0 = time.perf_counter()
    for _ in range(3):
        step()
    sync(dev)
    first = time.perf_counter() - t0
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(steps):
            loss = step()
        sync(dev)
        ts.append((time.perf_counter() - t0) / steps)
    assert torch.isfinite(loss), "torch reference diverged"
    med = float(np.median(ts))
    return first, med, float((max(ts) - min(ts)) / med)


def time_jax(model_cfg: ModelConfig, sweep, batch: int, steps: int, repeats: int, precision: str | None):
    import jax

    from inrjax.inr.data import make_fit_data
    from inrjax.inr.train import Hyper, TrainConfig, make_fit

    jax.config.update("jax_default_matmul_precision", precision)
    data = make_fit_data(sweep)
    train = TrainConfig(batch="pixels", batch_size=batch, steps=steps * (repeats + 1), steps_per_chunk=steps)
    fit = make_fit(model_cfg, train, sweep.num_frames, sweep.image_shape)
    hyper = Hyper.from_config(train)
    state = jax.jit(fit.init)(jax.random.PRNGKey(0), data, hyper)
    run = jax.jit(fit.run_chunk, donate_argnums=0)
    state, m, first, times = common.time_chunks(run, state, (data, hyper), repeats)
    ts = [t / steps for t in times]
    jax.config.update("jax_default_matmul_precision", None)
    med = float(np.median(ts))
    return first, med, float((max(ts) - min(ts)) / med)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--batch", type=int, default=65536)
    ap.add_argument("--px", type=int, default=256)
    ap.add_argument("--frames", type=int, default=32)
    ap.add_argument("--steps", type=int, default=50, help="steps per timed run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--depth", type=int, default=6)
    ap.add_argument("--width", type=int, default=256)
    ap.add_argument("--freqs", type=int, default=10)
    ap.add_argument("--precisions", default="float32,tensorfloat32,bf16")
    ap.add_argument("--no-compile", action="store_true")
    ap.add_argument("--json")
    args = ap.parse_args()
    dev = torch.device("cuda" if torch.cuda.is_available() else "cpu")
    cfg = ModelConfig(num_freqs=args.freqs, depth=args.depth, width=args.width)
    flop = 3 * flops_per_point(cfg)
    sweep, _ = common.paper_sweep(args.frames, args.px)
    from inrjax.data import calibration

    fan = calibration.data_mask(sweep).reshape(-1)
    from inrjax.inr.data import make_fit_data

    fd = make_fit_data(sweep)
    t = lambda a, dt=None: torch.as_tensor(np.array(a), device=dev, dtype=dt)  # noqa: E731
    data = (t(sweep.frames, torch.float32), t(sweep.labels, torch.long), t(sweep.W_T_I, torch.float32),
            torch.arange(sweep.num_frames, device=dev), t(np.flatnonzero(fan), torch.long),
            torch.ones(sweep.num_frames, device=dev), t(fd.center_mm, torch.float32),
            t(fd.half_extent_mm, torch.float32), sweep.image_shape[1])
    rel = check_identical(cfg, dev)
    print(f"torch vs jax forward, same weights, float32: rel err {rel:.2e}", flush=True)
    if not rel < 1e-4:
        raise SystemExit("torch reference is not the same function as the JAX model")
    rows = []
    info = {"forward_rel_err_vs_jax": rel, **common.device_info(), "torch": torch.__version__,
            "torch_device": torch.cuda.get_device_name() if dev.type == "cuda" else "cpu"}
    for prec in args.precisions.split(","):
        torch.set_float32_matmul_precision("highest" if prec == "float32" else "high")
        torch.backends.cudnn.allow_tf32 = prec != "float32"
        autocast = prec == "bf16"
        variants = ["eager"] + ([] if args.no_compile else ["compile"])
        res = {"precision": prec, "batch": args.batch}
        for var in variants:
            torch.manual_seed(0)
            model = Field(cfg).to(dev)
            opt = torch.optim.Adam(model.parameters(), lr=1e-3, betas=(0.9, 0.999), eps=1e-8)
            step = make_step(model, opt, data, args.batch, autocast)
            if var == "compile":
                step = torch.compile(step)
            first, dt, spread = time_torch(step, args.steps, args.repeats, dev)
            res[f"torch_{var}_step_ms"] = 1e3 * dt
            res[f"torch_{var}_first_s"] = first
            res[f"torch_{var}_spread"] = spread
            print(f"torch {var:8s} {prec:14s} {1e3 * dt:8.3f} ms/step (first 3 steps {first:.1f} s)", flush=True)
        jcfg = dataclasses.replace(cfg, dtype="bfloat16") if autocast else cfg
        first, dt, spread = time_jax(jcfg, sweep, args.batch, args.steps, args.repeats,
                                     None if autocast else prec)
        res.update(jax_step_ms=1e3 * dt, jax_first_s=first, jax_spread=spread)
        print(f"jax            {prec:14s} {1e3 * dt:8.3f} ms/step", flush=True)
        res["jax_tflops"] = args.batch * flop / dt / 1e12
        for var in variants:
            res[f"speedup_vs_{var}"] = res[f"torch_{var}_step_ms"] / res["jax_step_ms"]
        rows.append(res)
    print(f"\n== JAX vs PyTorch {torch.__version__}, batch {args.batch}, on {info['torch_device']}")
    cols = ["precision", "jax_step_ms", "torch_eager_step_ms", "speedup_vs_eager"]
    if not args.no_compile:
        cols += ["torch_compile_step_ms", "speedup_vs_compile"]
    print(common.table(rows, cols + ["jax_tflops"]))
    common.write_json(args.json, {**info, "args": vars(args), "rows": rows})


if __name__ == "__main__":
    main()
