"""Bad settings and unsafe runs are refused by name before any work, and nothing written is lost.

Settings: each out-of-range value names its key, the value and the allowed range, when the config
is built (so the CLI, ``inrjax.app.run.run`` and every tool that builds a config refuse it alike).
Runs: a folder holding a finished run is not overwritten, a ``resume_from`` with nothing to resume
is refused, a data error writes nothing, a non-finite loss stops the fit naming the chunk, the
head and the last finite checkpoint, and a collapsed label head ends the run non-zero.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from inrjax.app import config as config_lib
from inrjax.app import run as run_lib
from inrjax.app.cli import refuse_used_run_dir
from inrjax.settings import SettingError
from inrjax.types import SweepError

from test_configs import CONFIGS

REPO = Path(__file__).resolve().parents[1]


def _typed(*overrides: str) -> config_lib.Config:
    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        return config_lib.to_typed(compose(config_name="config", overrides=list(overrides)))


@pytest.mark.parametrize("override, message", [
    ("train.steps=0", "train.steps=0 is out of range: must be an integer >= 1"),
    ("train.steps_per_chunk=0", "train.steps_per_chunk=0 is out of range: must be an integer >= 1"),
    ("train.batch_size=0", "train.batch_size=0 is out of range: must be an integer >= 1"),
    ("train.epochs=0", "train.epochs=0 is out of range"),
    ("train.lr=0", "train.lr=0.0 is out of range: must be a finite number > 0"),
    ("train.lr=-1e-3", "train.lr=-0.001 is out of range"),
    ("train.keep=final", "train.keep='final' is out of range: must be one of 'last', 'best', 'ema'"),
    ("train.ema_decay=1.0", "train.ema_decay=1.0 is out of range: must be in (0.0, 1.0)"),
    ("sampling.spacing_mm=0", "sampling.spacing_mm=0.0 is out of range: must be a finite number > 0"),
    ("sampling.spacing_mm=-1", "sampling.spacing_mm=-1.0 is out of range"),
    ("sampling.supersample=0", "sampling.supersample=0 is out of range"),
    ("seeds=0", "seeds=0 is out of range: must be an integer >= 1"),
    ("inr.depth=0", "inr.depth=0 is out of range: must be an integer >= 1"),
    ("inr.dtype=float16", "inr.dtype='float16' is out of range"),
    ("data.holdout_every=-1", "data.holdout_every=-1 is out of range: must be an integer >= 0"),
    ("mesh.fps_k=0", "mesh.fps_k=0 is out of range"),
    ("breathing.stride=0", "breathing.stride=0 is out of range"),
    ("+train.stpes=5", "unknown key train.stpes"),
    ("+unknown_top=1", "unknown key 'unknown_top'"),
])
def test_out_of_range_settings_are_refused_by_key_value_and_range(override, message):
    with pytest.raises(SettingError) as e:
        _typed(override)
    assert message in str(e.value)


def test_the_stage_dataclasses_refuse_the_same_values_outside_hydra():
    from inrjax.inr.siren import ModelConfig
    from inrjax.inr.train import TrainConfig

    with pytest.raises(SettingError, match=r"train\.steps_per_chunk=0"):
        TrainConfig(steps_per_chunk=0)
    with pytest.raises(SettingError, match=r"inr\.width=0"):
        ModelConfig(width=0)
    cfg = _typed()
    with pytest.raises(SettingError, match=r"seeds=0"):
        dataclasses.replace(cfg, seeds=0)  # replace re-validates


def test_every_shipped_config_passes_validation():
    """The presets themselves are inside the ranges (else the checks would refuse real runs)."""
    for group in ("inr", "train", "mesh", "qc", "breathing", "data", "scan", "debug"):
        for f in sorted((CONFIGS / group).glob("*.yaml")):
            _typed(f"{group}={f.stem}")
    for f in sorted((CONFIGS / "experiment").glob("*.yaml")):
        _typed(f"experiment={f.stem}")


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "JAX_PLATFORMS": "cpu"}
    return subprocess.run([sys.executable, "-m", "inrjax", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)


def test_cli_refuses_a_bad_setting_with_status_2_and_writes_no_run(tmp_path):
    run_dir = tmp_path / "run"
    r = _cli("debug=tiny", "train.steps_per_chunk=0", f"hydra.run.dir={run_dir}", cwd=REPO)
    assert r.returncode == 2, r.stderr[-2000:]
    assert "error: train.steps_per_chunk=0 is out of range: must be an integer >= 1" in r.stderr
    assert "Traceback" not in r.stderr
    assert not (run_dir / "config.json").exists()


def test_cli_refuses_a_folder_that_holds_a_run_before_hydra_writes_into_it(tmp_path):
    run_dir = tmp_path / "run"
    (run_dir / ".hydra").mkdir(parents=True)
    for name, text in (("metrics.json", '{"a": 1}'), ("config.json", '{"b": 2}'), (".hydra/config.yaml", "c: 3")):
        (run_dir / name).write_text(text)
    before = {p: p.read_bytes() for p in run_dir.rglob("*") if p.is_file()}
    r = _cli("debug=tiny", f"hydra.run.dir={run_dir}", cwd=REPO)
    assert r.returncode == 2 and "already holds a finished run" in r.stderr, r.stderr[-2000:]
    assert {p: p.read_bytes() for p in run_dir.rglob("*") if p.is_file()} == before
    assert refuse_used_run_dir([f"hydra.run.dir={run_dir}", "overwrite=true"]) is None
    (run_dir / "metrics.json").unlink()
    assert "already holds a started run" in refuse_used_run_dir([f"hydra.run.dir={run_dir}"])
    assert refuse_used_run_dir([f"hydra.run.dir={tmp_path / 'new'}"]) is None


def test_run_refuses_a_finished_run_folder_and_a_resume_with_nothing_to_resume(tmp_path):
    cfg = _typed("progress=false", "data=synthetic", "breathing=none")
    finished = tmp_path / "finished"
    finished.mkdir()
    (finished / "metrics.json").write_text('{"kept": true}')
    with pytest.raises(run_lib.RunRefusedError, match="already holds a finished run"):
        run_lib.run(cfg, finished)
    assert sorted(p.name for p in finished.iterdir()) == ["metrics.json"]
    with pytest.raises(run_lib.RunRefusedError, match="no such run folder"):
        run_lib.run(dataclasses.replace(cfg, resume_from=str(tmp_path / "missing")), tmp_path / "a")
    (tmp_path / "empty").mkdir()
    with pytest.raises(run_lib.RunRefusedError, match="holds no checkpoints"):
        run_lib.run(dataclasses.replace(cfg, resume_from=str(tmp_path / "empty")), tmp_path / "b")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
    with pytest.raises(SettingError, match="needs checkpoint=true"):
        dataclasses.replace(cfg, resume_from=str(tmp_path / "empty"), checkpoint=False)


def test_a_data_error_in_a_started_run_folder_overwrites_nothing(tmp_path):
    (tmp_path / "config.json").write_text('{"the": "earlier run"}')
    cfg = _typed("progress=false", "data=npz", f"data.path={tmp_path / 'missing.npz'}")
    with pytest.raises(SweepError, match="no such sweep file"):
        run_lib.run(cfg, tmp_path)
    assert (tmp_path / "config.json").read_text() == '{"the": "earlier run"}'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["config.json"]


def test_non_finite_loss_stops_the_fit_naming_chunk_head_and_last_checkpoint(tmp_path):
    """Two finite chunks are saved; resumed with lr = inf, the first update makes every parameter
    inf or NaN (Adam's step is lr * m / (sqrt(v) + eps): inf for a non-zero gradient, NaN for a
    zero one), so the next step's losses are NaN on any float arithmetic."""
    from inrjax.data.synthetic import default_geometry, tube_sweep
    from inrjax.inr.data import make_fit_data
    from inrjax.inr.loop import NonFiniteLossError, run_fit
    from inrjax.inr.siren import ModelConfig
    from inrjax.inr.train import Hyper, TrainConfig, make_fit
    from inrjax.io.checkpoints import CheckpointStore

    sweep, _ = tube_sweep(num_frames=6, length_mm=18.0, geometry=default_geometry(12, 12))
    data = make_fit_data(sweep)
    tc = TrainConfig(batch="pixels", batch_size=32, steps=8, steps_per_chunk=2)
    fit = make_fit(ModelConfig(num_freqs=2, depth=2, width=16), tc, sweep.num_frames, sweep.image_shape)
    store = CheckpointStore(tmp_path / "ckpt", {"test": 1})
    key = jax.random.PRNGKey(0)
    run_fit(fit, data, key, Hyper.from_config(tc), checkpoints=store, progress=False, stop_after_chunks=2)
    assert store.all_steps() == [1, 2]
    bad = Hyper.from_config(tc).replace(lr=jnp.asarray(jnp.inf, jnp.float32))
    with pytest.raises(NonFiniteLossError) as e:
        run_fit(fit, data, key, bad, checkpoints=store, progress=False)
    msg = str(e.value)
    assert "chunk 3 of 4 (steps 5-6)" in msg
    assert "intensity (mse = nan)" in msg and "label (ce = nan)" in msg
    assert f"the last finite checkpoint is chunk 2 in {store.directory}" in msg
    assert store.all_steps() == [1, 2]  # the non-finite state was not saved


def test_collapsed_label_head_writes_its_outputs_and_ends_non_zero(tmp_path):
    """With ``semantic_lambda = 0`` the label head gets no gradient: it stays at its initial,
    near-uniform logits (cross-entropy near ln 2 = 0.69 nats), far above half the prior's entropy
    (a 10 mm tube in a 64 x 64 fan: H(p) under 0.5 nats), so ``label_collapsed`` is set."""
    cfg = _typed("progress=false", "data=synthetic", "breathing=none", "baseline=none", "train.steps=20",
                 "train.semantic_lambda=0", "data.num_frames=16", "sampling.spacing_mm=2")
    with pytest.raises(run_lib.LabelCollapsedError, match="allow_label_collapse=true"):
        run_lib.run(cfg, tmp_path / "refused")
    import json

    assert json.loads((tmp_path / "refused" / "metrics.json").read_text())["label_collapsed"] is True
    metrics = run_lib.run(dataclasses.replace(cfg, allow_label_collapse=True), tmp_path / "allowed")
    assert metrics["label_collapsed"] is True
