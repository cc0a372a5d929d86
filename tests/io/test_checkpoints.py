"""Checkpoints: a killed fit resumes to the same result; corrupt latest falls back (whole-file garbage,
a few overwritten bytes, one flipped byte, a missing digest, wrong arrays) and is moved aside; config
changes refused; the provenance a run records."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import warnings
from pathlib import Path

import jax
import numpy as np
import pytest

from inrjax.io.checkpoints import DIGEST, CheckpointMismatchError, CheckpointStore, file_digests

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


def _big(step):
    """A state with a 64x64 float32 array, so the newest step's data file is a few KB."""
    w = np.random.default_rng(step).standard_normal((64, 64)).astype(np.float32)
    return {"w": w, "b": np.arange(5, dtype=np.float32) * step, "step": np.full((), step, np.int32)}


def _three_steps(tmp_path):
    store = CheckpointStore(tmp_path, {"a": 1})
    for step in (1, 2, 3):
        assert store.save(step, _big(step), [{"chunk": step}])
    return store


def _largest_data_file(step_dir):
    files = [Path(r) / f for r, _, fs in os.walk(step_dir / "state" / "ocdbt.process_0" / "d") for f in fs]
    return max(files, key=lambda f: f.stat().st_size)


def _assert_exact(state, want):
    assert set(state) == set(want)
    for k in want:
        np.testing.assert_array_equal(np.asarray(state[k]), want[k], err_msg=k)
        assert np.asarray(state[k]).dtype == want[k].dtype


def _restore_expecting_fallback(tmp_path, match):
    store = CheckpointStore(tmp_path, {"a": 1})
    with pytest.warns(UserWarning, match=match):
        step, state, hist = store.restore_latest(_big(0))
    assert step == 2 and store.restored_step == 2 and hist == [{"chunk": 2}]
    _assert_exact(state, _big(2))
    assert not (tmp_path / "3").exists() and (tmp_path / "corrupt-3-0").is_dir()
    assert store.all_steps() == [1, 2]
    return store


def test_overwritten_bytes_fall_back_and_step_is_moved_aside(tmp_path):
    _three_steps(tmp_path)
    data = _largest_data_file(tmp_path / "3")
    assert data.stat().st_size > 4096
    raw = bytearray(data.read_bytes())
    mid = len(raw) // 2
    raw[mid:mid + 64] = bytes(range(64))
    data.write_bytes(bytes(raw))
    rel = data.relative_to(tmp_path / "3").as_posix()
    store = _restore_expecting_fallback(tmp_path, f"step 3 .* corrupt .*file {rel} ")
    # The step number is free again: a later save writes a fresh step 3 that then restores.
    assert store.save(3, _big(30), [{"chunk": 3}])
    assert store.all_steps() == [1, 2, 3]
    with warnings.catch_warnings():
        warnings.filterwarnings("error", message=".*corrupt.*")
        step, state, hist = CheckpointStore(tmp_path, {"a": 1}).restore_latest(_big(0))
    assert step == 3 and hist == [{"chunk": 3}]
    _assert_exact(state, _big(30))
    # Damaged twice: the second one goes beside the first.
    (tmp_path / "3" / DIGEST).unlink()
    with pytest.warns(UserWarning, match="corrupt-3-1"):
        assert CheckpointStore(tmp_path, {"a": 1}).restore_latest(_big(0))[0] == 2


@pytest.mark.parametrize("where", [0, 1, 0.25, 0.5, 0.75, -1])
@pytest.mark.parametrize("mask", [0x01, 0xFF])
def test_single_flipped_byte_is_detected(tmp_path, where, mask):
    _three_steps(tmp_path)
    data = _largest_data_file(tmp_path / "3")
    raw = bytearray(data.read_bytes())
    i = int(where * len(raw)) if isinstance(where, float) else where % len(raw)
    raw[i] ^= mask
    data.write_bytes(bytes(raw))
    _restore_expecting_fallback(tmp_path, f"step 3 .* corrupt .*file state/ocdbt.process_0/d/{data.name} ")


def test_missing_digest_is_unverified(tmp_path):
    """A step cut off between orbax's rename and the digest write counts as damaged."""
    _three_steps(tmp_path)
    (tmp_path / "3" / DIGEST).unlink()
    _restore_expecting_fallback(tmp_path, f"step 3 .* corrupt .*{DIGEST} is missing")


def test_unreadable_digest_is_unverified(tmp_path):
    _three_steps(tmp_path)
    (tmp_path / "3" / DIGEST).write_text("{not json")
    _restore_expecting_fallback(tmp_path, f"step 3 .* corrupt .*{DIGEST} is missing or unreadable")


def test_wrong_arrays_with_consistent_files_are_detected(tmp_path):
    """Bytes already wrong when the files were hashed (here: step 2's state under step 3) are caught by
    the array digest, which names the array."""
    _three_steps(tmp_path)
    step3 = tmp_path / "3"
    shutil.rmtree(step3 / "state")
    shutil.copytree(tmp_path / "2" / "state", step3 / "state")
    digest = json.loads((step3 / DIGEST).read_text())
    digest["files"] = file_digests(step3)
    (step3 / DIGEST).write_text(json.dumps(digest))
    _restore_expecting_fallback(tmp_path, r"step 3 .* corrupt .*array \['b'\] does not match")


def test_old_steps_are_deleted_whole(tmp_path):
    store = CheckpointStore(tmp_path, {"a": 1}, max_to_keep=2)
    for step in (1, 2, 3, 4):
        store.save(step, _big(step), [])
    assert store.all_steps() == [3, 4] and store.last_step() == 4
    assert sorted(p.name for p in tmp_path.iterdir()) == ["3", "4", "fingerprint.json"]
    assert store.check(3) is None and store.check(4) is None
    assert not store.save(4, _big(5), [])  # orbax skips an existing step; its digest stays
    assert store.check(4) is None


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
