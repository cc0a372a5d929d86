"""Run by test_sharding.py in a fresh process with 4 forced host devices."""

from __future__ import annotations

import os

os.environ["XLA_FLAGS"] = os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=4"
os.environ["JAX_PLATFORMS"] = "cpu"

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from inrjax.data.synthetic import default_geometry, tube_sweep  # noqa: E402
from inrjax.inr.data import make_fit_data, stack_fit_data  # noqa: E402
from inrjax.inr.loop import run_fit  # noqa: E402
from inrjax.inr.sharding import volunteer_mesh  # noqa: E402
from inrjax.inr.siren import ModelConfig  # noqa: E402
from inrjax.inr.train import Hyper, TrainConfig, make_fit  # noqa: E402

assert jax.device_count() == 4, jax.devices()
V = 6  # not a multiple of 4: exercises padding
sweeps = [tube_sweep(num_frames=6 + v % 3, length_mm=20.0, geometry=default_geometry(12, 12), start_y_mm=v)[0]
          for v in range(V)]
data = stack_fit_data([make_fit_data(s) for s in sweeps])
tc = TrainConfig(batch="pixels", batch_size=64, steps=20, steps_per_chunk=10)
fit = make_fit(ModelConfig(num_freqs=2, depth=2, width=16), tc, data.frames.shape[1], (12, 12))
keys = jnp.stack([jax.random.fold_in(jax.random.PRNGKey(0), v) for v in range(V)])
hyper = jax.tree.map(lambda x: jnp.repeat(x[None], V), Hyper.from_config(tc))
one, _ = run_fit(fit, data, keys, hyper, cohort=True, progress=False)
mesh = volunteer_mesh()
four, _ = run_fit(fit, data, keys, hyper, cohort=True, progress=False, mesh=mesh)
leaf = jax.tree.leaves(four.params)[0]
print("devices_used", len(leaf.sharding.device_set) if hasattr(leaf, "sharding") else 1)
print("shape", leaf.shape[0])
err = max(float(np.max(np.abs(np.asarray(a) - np.asarray(b)))) for a, b in
          zip(jax.tree.leaves(one.params), jax.tree.leaves(four.params)))
print("max_abs_diff", err)
