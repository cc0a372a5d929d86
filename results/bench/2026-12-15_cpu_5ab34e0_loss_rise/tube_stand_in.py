"""Does the paper network's training loss drift up under a long constant-lr slice schedule? CPU.

    python results/bench/2026-12-15_cpu_5ab34e0_loss_rise/tube_stand_in.py DTYPE LR_FINAL_FACTOR EPOCHS FRAMES PX [WIDTH] [SPECKLE]
"""
import sys, time, json, dataclasses
from pathlib import Path
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # bench/
import jax, numpy as np
import common
from inrjax.inr.siren import ModelConfig
from inrjax.inr.train import Hyper, TrainConfig, make_fit
from inrjax.inr.data import make_fit_data
dtype, lrf, epochs, frames, px = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
width = int(sys.argv[6]) if len(sys.argv) > 6 else 256
sweep, _ = common.paper_sweep(frames, px, breathing_mm=0.0)
noise = float(sys.argv[7]) if len(sys.argv) > 7 else 0.0
if noise > 0:  # speckle-like: multiplicative Rayleigh-distributed noise, mean 1, clipped to [0, 1]
    rng = np.random.default_rng(0)
    f = np.asarray(sweep.frames)
    r = rng.rayleigh(1.0, f.shape); r = r / r.mean()
    sweep = dataclasses.replace(sweep, frames=np.clip(f * (1 + noise * (r - 1)), 0, 1).astype(f.dtype))
train_mask, held = common.holdout_split(sweep)
data = make_fit_data(sweep, train_mask=train_mask)
n = sweep.num_frames
model = ModelConfig(num_freqs=10, depth=6, width=width, dtype=dtype)
ch = 10
train = TrainConfig(batch="slice", epochs=epochs, steps_per_chunk=n * ch, lr=1e-4, lr_final_factor=lrf)
fit = make_fit(model, train, n, sweep.image_shape, pixels_per_slice=int(data.num_pixels))
hyper = Hyper.from_config(train)
state = jax.jit(fit.init)(jax.random.PRNGKey(0), data, hyper)
run = jax.jit(fit.run_chunk, donate_argnums=0)
out = []
t0 = time.time()
for c in range(epochs // ch):
    state, m = run(state, data, hyper)
    m = {k: float(v) for k, v in m.items()}
    out.append({"epoch": (c + 1) * ch, **m})
    print(dtype, lrf, (c + 1) * ch, round(m["ce"], 5), round(m["mse"], 5), round(time.time() - t0), flush=True)
json.dump(out, open(f"tube_{dtype}_{lrf}_{width}_{noise}.json", "w"))
