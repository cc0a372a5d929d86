"""Shared pieces of the fit benchmarks: the tube sweep, hardware ceilings, timing, quality.

Not a test, not part of the package. Every benchmark script takes size flags, so the same
script runs tiny on a CPU and at full size on a GPU; ``bench/gpu_suite.sh`` runs them all.
"""

from __future__ import annotations

import json
import os
import platform
import time
from typing import Any, Callable

import jax
import jax.numpy as jnp
import numpy as np

from inrjax.data import calibration
from inrjax.data.synthetic import TubePhantom, default_geometry, tube_sweep
from inrjax.grid import Grid
from inrjax.inr.data import bounding_box_mm, make_fit_data
from inrjax.io.results import git_sha
from inrjax.sampling.coverage import coverage_mask
from inrjax.sampling.grid import make_evaluator

RADIUS_MM = 10.0  # the default job's tube (configs/data/synthetic.yaml)


def paper_sweep(frames: int, px: int, start_y_mm: float = 0.0, breathing_mm: float = 0.0):
    """The analytic tube sweep with ``frames`` frames of ``px x px``; length 2 mm per frame as the
    default job (48 frames over 96 mm)."""
    return tube_sweep(num_frames=frames, length_mm=2.0 * frames, geometry=default_geometry(px, px),
                      phantom=TubePhantom(radius_mm=RADIUS_MM), start_y_mm=start_y_mm,
                      breathing_mm=breathing_mm)


def holdout_split(sweep, every: int = 4):
    """``(train_mask, held_mask)`` as the pipeline draws them (every 4th frame held out)."""
    from inrjax.breathing.selection import holdout_mask

    held = holdout_mask(sweep.num_frames, every)
    return ~held, held


def device_info() -> dict[str, Any]:
    d = jax.devices()[0]
    info = {"device": str(d), "device_kind": getattr(d, "device_kind", ""), "backend": jax.default_backend(),
            "jax": jax.__version__, "host": platform.node()}
    info["git_sha"] = git_sha()  # $INRJAX_GIT_SHA first: the device's .git is stale
    return info


def block(x):
    return jax.block_until_ready(x)


def time_chunks(run: Callable, state, args: tuple, repeats: int):
    """Time a state-threading compiled chunk ``run(state, *args) -> (state, metrics)``.

    Returns ``(state, metrics, first_s, times_s)``: the first call (compile included), then
    ``repeats`` blocked calls.
    """
    t0 = time.perf_counter()
    state, m = run(state, *args)
    block(m)
    first = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        state, m = run(state, *args)
        block(m)
        times.append(time.perf_counter() - t0)
    return state, m, first, times


def random_training_batch(batch: int, num_classes: int, seed: int = 1):
    """A synthetic step's data: ``(points [B, 3] in [-1, 1]^3, intensity [B] in [0, 1],
    label [B] int32 in [0, num_classes), ones [B] float32)`` (the ones serve as both loss weights)."""
    k = jax.random.split(jax.random.PRNGKey(seed), 3)
    return (jax.random.uniform(k[0], (batch, 3), jnp.float32, -1.0, 1.0),
            jax.random.uniform(k[1], (batch,), jnp.float32),
            jax.random.randint(k[2], (batch,), 0, num_classes),
            jnp.ones(batch, jnp.float32))


def median_time(fn: Callable[[], Any], repeats: int, warmup: int = 1) -> tuple[float, list[float]]:
    """Median wall seconds of ``fn()`` (blocked) over ``repeats`` runs after ``warmup``."""
    for _ in range(warmup):
        block(fn())
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        block(fn())
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), ts


def matmul_ceiling(n: int, precision: str, repeats: int = 10, inner: int = 4) -> dict[str, float]:
    """Measured TFLOP/s of an ``n x n x n`` matmul under ``jax_default_matmul_precision=precision``.

    ``precision="bf16_operands"`` multiplies bfloat16 arrays (f32 accumulation), the ceiling of the
    model's bf16 compute dtype. Random (never zero) inputs, rotated over ``inner`` sets so repeated
    runs do not reuse one pair from cache; ``inner`` products per timed call.
    """
    dt_in = jnp.bfloat16 if precision == "bf16_operands" else jnp.float32
    keys = jax.random.split(jax.random.PRNGKey(7), 2 * inner)
    a = [jax.random.normal(k, (n, n), jnp.float32).astype(dt_in) for k in keys[:inner]]
    b = [jax.random.normal(k, (n, n), jnp.float32).astype(dt_in) for k in keys[inner:]]
    ctx = jax.default_matmul_precision(precision) if precision != "bf16_operands" else _null()
    with ctx:
        @jax.jit
        def run(a, b):
            return [jnp.dot(x, y, preferred_element_type=jnp.float32) for x, y in zip(a, b)]

        t, _ = median_time(lambda: run(a, b), repeats)
        # error against a float64 host reference on a corner, so a broken mode shows
        out = np.asarray(run(a, b)[0][:64, :64], np.float64)
    ref = np.asarray(a[0][:64].astype(jnp.float32), np.float64) @ np.asarray(b[0][:, :64].astype(jnp.float32),
                                                                             np.float64)
    rel = float(np.linalg.norm(out - ref) / np.linalg.norm(ref))
    return {"n": n, "tflops": inner * 2 * n**3 / t / 1e12, "seconds": t, "rel_err_vs_f64": rel}


class _null:
    def __enter__(self):
        return self

    def __exit__(self, *a):
        return False


def copy_ceiling(mbytes: int, repeats: int = 10) -> dict[str, float]:
    """Measured GB/s of a device-to-device pass (read + write counted) over ``mbytes`` MB."""
    n = mbytes * 2**20 // 4
    x = jax.random.uniform(jax.random.PRNGKey(3), (n,), jnp.float32) + 0.5
    f = jax.jit(lambda x: x * 1.0001)  # one read, one write; not an identity XLA could elide
    t, _ = median_time(lambda: f(x), repeats)
    return {"mbytes": mbytes, "gbps": 2 * n * 4 / t / 1e9, "seconds": t}


def measure_ceilings(matmul_n: int, copy_mb: int, precisions: list[str]) -> dict[str, Any]:
    out = {"copy": copy_ceiling(copy_mb), "matmul": {}}
    for p in precisions:
        out["matmul"][p] = matmul_ceiling(matmul_n, p)
    return out


_GRIDS: dict = {}
_EVALUATORS: dict = {}


def _foreground(fit_apply, state, grid: Grid, chunk: int) -> np.ndarray:
    """``1 - p(background)`` on ``grid``, as ``sample_field`` computes it, with the evaluator
    compiled once per model (``sample_field`` builds, so compiles, a new one on every call)."""
    key = (id(fit_apply), chunk)
    if key not in _EVALUATORS:
        _EVALUATORS[key] = (fit_apply, make_evaluator(fit_apply, chunk))  # keep apply alive: id stays unique
    evaluate = _EVALUATORS[key][1]
    args = (state.kept_params, jnp.asarray(state.center_mm, jnp.float32), jnp.asarray(state.half_extent_mm, jnp.float32),
            jnp.asarray(grid.origin_mm, jnp.float32), jnp.asarray(grid.spacing_mm, jnp.float32),
            jnp.asarray(grid.shape, jnp.int32))
    n = grid.num_voxels
    parts = [evaluate(*args, jnp.asarray(s, jnp.int32))[1][:, 0] for s in range(0, n, chunk)]
    bg = np.concatenate(jax.device_get(parts))[:n]
    return (1.0 - bg).reshape(grid.shape)


def radius_error_mm(fit_apply, state, sweep, train_mask, spacing_mm: float = 1.0, chunk: int = 262144) -> dict:
    """The pipeline's radius check: the field's foreground on a grid over the trained region,
    zeroed outside coverage, per-slice equivalent radius against the truth (``inrjax.app.run.run``)."""
    from inrjax.metrics.holdout import equivalent_radius_mm

    key = (id(sweep), spacing_mm, np.asarray(train_mask).tobytes())
    if key not in _GRIDS:  # the grid and the coverage are the sweep's, not the fit's: once
        fan = calibration.data_mask(sweep)
        lo, hi = bounding_box_mm(sweep.W_T_I[train_mask], fan)
        # a long sweep (300 frames of the tube: 600 mm) at 1 mm exceeds the grid's 512 per axis
        spacing_mm = max(spacing_mm, float(np.max(np.asarray(hi) - np.asarray(lo))) / 500.0)
        grid = Grid.covering(lo, hi, spacing_mm)
        _GRIDS[key] = grid, coverage_mask(sweep.W_T_I[train_mask], fan, grid)
    grid, covered = _GRIDS[key]
    fg = np.where(covered, _foreground(fit_apply, state, grid, chunk), 0.0)
    r = equivalent_radius_mm(fg, grid.spacing_mm)
    return {"radius_mean_mm": float(r.mean()), "radius_error_mm": float(abs(r.mean() - RADIUS_MM)),
            "radius_max_abs_error_mm": float(np.abs(r - RADIUS_MM).max())}


def fit_data_for(sweep, train_mask=None):
    return make_fit_data(sweep, train_mask=train_mask)


def write_json(path: str | None, obj: Any) -> None:
    if not path:
        return
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as f:
        json.dump(obj, f, indent=2, default=float)


def table(rows: list[dict[str, Any]], cols: list[str]) -> str:
    """Aligned text table of ``rows`` restricted to ``cols``."""
    fmt = lambda v: f"{v:.4g}" if isinstance(v, float) else str(v)  # noqa: E731
    cells = [[fmt(r.get(c, "")) for c in cols] for r in rows]
    widths = [max(len(c), *(len(x[i]) for x in cells)) if cells else len(c) for i, c in enumerate(cols)]
    lines = ["  ".join(c.rjust(w) for c, w in zip(cols, widths))]
    lines += ["  ".join(x.rjust(w) for x, w in zip(r, widths)) for r in cells]
    return "\n".join(lines)
