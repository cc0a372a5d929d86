"""The host loop takes its checkpoint store as an argument: ``inr/`` imports nothing of ``io/``, and
any object with the :class:`~inrjax.inr.loop.Checkpoints` methods resumes a fit exactly."""

from __future__ import annotations

import ast
from pathlib import Path

import jax
import numpy as np

import inrjax.inr
from inrjax.data.synthetic import default_geometry, tube_sweep
from inrjax.inr.data import make_fit_data
from inrjax.inr.loop import run_fit
from inrjax.inr.siren import ModelConfig
from inrjax.inr.train import Hyper, TrainConfig, make_fit


def test_inr_imports_no_io():
    for path in sorted(Path(inrjax.inr.__file__).parent.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            assert not any(n == "inrjax.io" or n.startswith("inrjax.io.") for n in names), (path.name, names)


class MemoryCheckpoints:
    """A :class:`~inrjax.inr.loop.Checkpoints` store in a dict (host copies of the states)."""

    def __init__(self, every: int):
        self.every, self.directory, self.saved = every, "<memory>", {}

    def all_steps(self) -> list[int]:
        return sorted(self.saved)

    def restore_latest(self, like):
        if not self.saved:
            return None
        step = max(self.saved)
        state, history = self.saved[step]
        return step, state, list(history)

    def save(self, step, state, history) -> bool:
        self.saved[step] = (jax.device_get(state), list(history))
        return True


def test_any_store_with_the_protocol_resumes_exactly():
    sweep, _ = tube_sweep(num_frames=6, length_mm=18.0, geometry=default_geometry(12, 12))
    data = make_fit_data(sweep)
    tc = TrainConfig(batch="pixels", batch_size=64, steps=40, steps_per_chunk=10, keep="best")
    fit = make_fit(ModelConfig(num_freqs=3, depth=2, width=16), tc, sweep.num_frames, sweep.image_shape)
    key, hyper = jax.random.PRNGKey(3), Hyper.from_config(tc)
    whole, whole_hist = run_fit(fit, data, key, hyper, progress=False)
    store = MemoryCheckpoints(every=2)
    run_fit(fit, data, key, hyper, checkpoints=store, progress=False, stop_after_chunks=3)
    assert store.all_steps() == [2]
    resumed, hist = run_fit(fit, data, key, hyper, checkpoints=store, progress=False)
    assert store.all_steps() == [2, 4] and [h["chunk"] for h in hist] == [1, 2, 3, 4]
    jax.tree.map(lambda a, b: np.testing.assert_array_equal(np.asarray(a), np.asarray(b)), resumed, whole)
    assert [h["loss"] for h in hist] == [h["loss"] for h in whole_hist]
