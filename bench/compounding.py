"""Benchmark (not a test): frames per second of freehand compounding, numpy vs JAX.

    JAX_PLATFORMS=cpu python bench/compounding.py            # this machine's CPU
    python bench/compounding.py --frames 400                   # whatever device JAX sees (GPU)

Input: PLUS's ``SpinePhantomFreehand`` sweep (21 frames of 820 x 616 uint8, 0.08 mm pixels)
repeated to ``--frames`` frames with small pose jitter (0.5 deg, 0.3 mm, fixed seed), into
PLUS's automatic 0.5 mm grid (the NN_MEAN / LN_MAXI configs of ``shared/data/plus``); no hole
filling (compounding only). Rows:

- ``numpy uint8``: :func:`inrjax.baselines.compounding.compound` on uint8 frames, the
  PLUS-exact integer path (running integer mean), host CPU, single thread.
- ``numpy float``: the same function on float32 frames (exact means).
- ``jax``: :func:`inrjax.baselines.compounding_jax.compound_jax` on uint8 frames (float maths),
  warm (compile excluded, timed separately), result copied back to the host.

Frames/s = frames compounded / wall seconds (median of ``--repeats``). numpy rows run on
``--numpy-frames`` frames (its cost is linear in frames) to keep the run short.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DATA = REPO.parent / "shared" / "data" / "plus"

# Searched (pages/docs/code): the PLUS paper (Lasso et al., IEEE TBME 2014), PlusLib docs and
# issues, vtkPlusVolumeReconstructor sources: no frames/s figure for PLUS's CPU reconstructor found.
PLUS_FIGURE = "PLUS CPU reconstructor: no published frames/s figure found (PLUS TBME 2014 paper, PlusLib docs/issues searched)"


def _jitter(rng: np.random.Generator, center_mm: np.ndarray, rot_rad: float, shift_mm: float) -> np.ndarray:
    """``[4, 4]`` small rigid motion about ``center_mm`` (world mm)."""
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    a = rng.uniform(-rot_rad, rot_rad)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    R = np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K  # Rodrigues
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = center_mm - R @ center_mm + rng.uniform(-shift_mm, shift_mm, 3)
    return T


def load_sweep(n_frames: int, seed: int = 0):
    """``frames [n, 616, 820]`` uint8, ``W_T_I [n, 4, 4]``, ``valid [n]``, options per config."""
    from inrjax.baselines.compounding import CompoundingOptions
    from inrjax.data import plus

    seq = plus.read_sequence(DATA / "SpinePhantomFreehand.igs.mha")
    opts = {}
    for name in ("NN_MEAN", "LN_MAXI"):
        cfg = plus.read_plus_config(DATA / f"Config_VolumeReconstruction_SpinePhantom_{name}.xml")
        W_T_I, ok = plus.transform_chain(seq, "Image", "Reference", cfg)
        o = CompoundingOptions.from_plus(cfg.volume_reconstruction, cfg.hole_filling)
        opts[name] = dataclasses.replace(o, fill_holes=False)
    rng = np.random.default_rng(seed)
    reps = -(-n_frames // seq.num_frames)
    idx = np.tile(np.arange(seq.num_frames), reps)[:n_frames]
    h, w = seq.frames.shape[1:]
    T = W_T_I[idx].copy()
    for i in range(seq.num_frames, n_frames):  # the first pass is PLUS's sweep unchanged
        c = (T[i] @ np.array([w / 2, h / 2, 0.0, 1.0]))[:3]
        T[i] = _jitter(rng, c, np.radians(0.5), 0.3) @ T[i]
    return seq.frames[idx], T, ok[idx], opts


def _time(fn, repeats: int) -> float:
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=200, help="frames for the JAX rows")
    ap.add_argument("--numpy-frames", type=int, default=42, help="frames for the numpy rows (0: skip numpy)")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--chunk", type=int, default=None, help="frames_per_chunk (default: 1 on CPU, 8 otherwise)")
    args = ap.parse_args()

    import jax

    from inrjax.baselines.compounding import auto_grid, compound
    from inrjax.baselines.compounding.paste_jax import compound_jax

    frames, T, valid, opts = load_sweep(max(args.frames, args.numpy_frames))
    dev = jax.devices()[0]
    cases = [
        ("NN MEAN", opts["NN_MEAN"]),
        ("LN MEAN", dataclasses.replace(opts["LN_MAXI"], compounding="MEAN")),
        ("LN MAXIMUM", opts["LN_MAXI"]),
    ]
    grid = auto_grid(T, valid, frames.shape[1:], opts["NN_MEAN"])  # one grid for every row
    nx, ny, nz = grid.shape
    print(f"frames {frames.shape[2]}x{frames.shape[1]} uint8, grid {nx}x{ny}x{nz} at {grid.spacing[0]} mm "
          f"({nx * ny * nz / 1e6:.1f} M voxels)")
    print(f"JAX device: {dev.platform} / {dev.device_kind} ({jax.device_count()} device(s)); "
          f"host CPUs: {os.cpu_count()}")
    rows = []
    for name, o in cases:
        if args.numpy_frames:
            n = args.numpy_frames
            f8, f32 = frames[:n], frames[:n].astype(np.float32)
            t = _time(lambda: compound(f8, T[:n], valid[:n], o, grid), args.repeats)
            rows.append((name, "numpy uint8 (PLUS-exact)", "cpu", n, t, None))
            t = _time(lambda: compound(f32, T[:n], valid[:n], o, grid), args.repeats)
            rows.append((name, "numpy float", "cpu", n, t, None))
        n = args.frames
        fr, TT, vv = frames[:n], T[:n], valid[:n]
        frames_dev = jax.device_put(fr)  # time compounding, not the host->device copy of the stack
        t0 = time.perf_counter()
        compound_jax(frames_dev, TT, vv, o, grid, frames_per_chunk=args.chunk)
        t_first = time.perf_counter() - t0
        t = _time(lambda: compound_jax(frames_dev, TT, vv, o, grid, frames_per_chunk=args.chunk), args.repeats)
        rows.append((name, "jax", dev.device_kind, n, t, t_first - t))

    print()
    print(f"{'mode':<11} {'implementation':<26} {'device':<20} {'frames':>6} {'seconds':>8} {'frames/s':>9} {'compile s':>9}")
    for name, impl, d, n, t, c in rows:
        cs = "" if c is None else f"{c:9.1f}"
        print(f"{name:<11} {impl:<26} {d:<20} {n:>6} {t:8.2f} {n / t:9.1f} {cs}")
    print()
    print(PLUS_FIGURE)


if __name__ == "__main__":
    main()
