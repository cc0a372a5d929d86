"""Checkpoints: a killed fit resumes to the same result; corrupt latest falls back; config changes
refused; the provenance a run records."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import jax
import numpy as np
import pytest

from inrjax.io.checkpoints import CheckpointMismatchError, CheckpointStore

WORKER = Path(__file__).with_name("fit_worker.py")


def _worker(ckpt, out, *extra):
    env = {**os.environ, "JAX_PLATFORMS": "cpu", "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([sys.executable, str(WORKER), str(ckpt), str(out), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def test_killed_run_resumes_identically(tmp_path):
    ref = _worker(tmp_path / "ref", tmp_path / "ref.npz")
    victim = _worker(tmp_path / "run", tmp_path / "run.npz", "--slow")
    for line in victim.stdout:
        if line.startswith("SAVED 3"):
            victim.send_signal(signal.SIGKILL)
            break
    victim.wait(timeout=120)
    assert victim.returncode == -signal.SIGKILL
    assert not (tmp_path / "run.npz").exists()
    resumed = _worker(tmp_path / "run", tmp_path / "run.npz")
    out, err = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, err[-2000:]
    first_saved = int(out.split()[1])
    assert first_saved > 3  # it resumed rather than starting again
    ref.communicate(timeout=300)
    assert ref.returncode == 0
    a, b = np.load(tmp_path / "ref.npz"), np.load(tmp_path / "run.npz")
    assert int(b["chunks"]) == int(a["chunks"]) == 8
    for k in a.files:
        np.testing.assert_allclose(a[k], b[k], rtol=0, atol=1e-6, err_msg=k)


def _state():
    return {"w": np.arange(6, dtype=np.float32).reshape(2, 3), "step": np.zeros((), np.int32)}


def test_corrupt_latest_falls_back(tmp_path):
    store = CheckpointStore(tmp_path, {"a": 1})
    for step in (1, 2, 3):
        s = _state()
        s["step"] = np.full((), step, np.int32)
        store.save(step, s, [{"chunk": step}])
    # Damage every file of the newest checkpoint's state.
    for f in (tmp_path / "3").rglob("*"):
        if f.is_file() and "state" in f.parts:
            f.write_bytes(b"\x00garbage")
    store = CheckpointStore(tmp_path, {"a": 1})
    with pytest.warns(UserWarning, match="step 3 .* corrupt"):
        step, state, hist = store.restore_latest(_state())
    assert step == 2 and int(state["step"]) == 2 and hist == [{"chunk": 2}]


def test_different_config_refused(tmp_path):
    CheckpointStore(tmp_path, {"train": {"lr": 1e-3}, "seed": 0}).save(1, _state(), [])
    with pytest.raises(CheckpointMismatchError, match="train.lr: checkpoint has 0.001, this run has 0.01"):
        CheckpointStore(tmp_path, {"train": {"lr": 1e-2}, "seed": 0})


def test_no_checkpoint_returns_none(tmp_path):
    assert CheckpointStore(tmp_path, {}).restore_latest(jax.tree.map(np.asarray, _state())) is None


def test_git_sha_prefers_the_variable(monkeypatch):
    """Runs on a copy whose ``.git`` is stale (the device tool's) record the sha they are given."""
    from inrjax.io import results

    monkeypatch.setenv("INRJAX_GIT_SHA", "c09e168")
    assert results.environment()["git_sha"] == "c09e168"
    monkeypatch.delenv("INRJAX_GIT_SHA")
    assert results.git_sha() != "c09e168"
