"""A tiny checkpointed fit run as a subprocess by test_checkpoints.py.

usage: fit_worker.py CKPT_DIR OUT_NPZ [--slow]
Prints "SAVED <chunk>" after each checkpoint; writes the final params and the kept ones (an EMA of
the parameters, so they depend on the whole history) to OUT_NPZ.
"""

from __future__ import annotations

import os
import sys
import time

os.environ.setdefault("JAX_PLATFORMS", "cpu")

import jax  # noqa: E402
import numpy as np  # noqa: E402

from inrjax.data.synthetic import default_geometry, tube_sweep  # noqa: E402
from inrjax.inr.data import make_fit_data  # noqa: E402
from inrjax.inr.loop import run_fit  # noqa: E402
from inrjax.inr.siren import ModelConfig  # noqa: E402
from inrjax.inr.train import Hyper, TrainConfig, make_fit  # noqa: E402
from inrjax.io.checkpoints import CheckpointStore  # noqa: E402

MODEL = ModelConfig(num_freqs=3, depth=2, width=32)
TRAIN = TrainConfig(batch="pixels", batch_size=256, steps=80, steps_per_chunk=10, lr_final_factor=0.1,
                    keep="ema", ema_decay=0.9)


def main(ckpt_dir: str, out: str, slow: bool) -> None:
    sweep, _ = tube_sweep(num_frames=10, length_mm=30.0, geometry=default_geometry(20, 20))
    data = make_fit_data(sweep)
    fit = make_fit(MODEL, TRAIN, sweep.num_frames, sweep.image_shape)
    store = CheckpointStore(ckpt_dir, {"model": repr(MODEL), "train": repr(TRAIN), "seed": 0})

    def saved(c):
        print(f"SAVED {c}", flush=True)
        if slow:
            time.sleep(0.3)  # widen the window in which the parent kills us

    state, hist = run_fit(fit, data, jax.random.PRNGKey(0), Hyper.from_config(TRAIN), checkpoints=store,
                          progress=False, on_checkpoint=saved)
    leaves = jax.tree_util.tree_leaves_with_path(jax.device_get({"params": state.params, "kept": state.kept_params}))
    np.savez(out, **{jax.tree_util.keystr(k): v for k, v in leaves}, loss=hist[-1]["loss"],
             chunks=len(hist))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], "--slow" in sys.argv)
