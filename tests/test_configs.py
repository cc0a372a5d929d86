"""Every config composes; the Hydra entry point runs single and multirun jobs."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from inrjax.app import config as config_lib

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
config_lib.register()

GROUP_OPTIONS = sorted(
    (p.parent.name, p.stem) for p in CONFIGS.glob("*/*.yaml") if p.parent.name not in ("hydra",)
)


@pytest.mark.parametrize("group,option", GROUP_OPTIONS)
def test_every_config_composes(group, option):
    in_defaults = f"- {group}:" in (CONFIGS / "config.yaml").read_text() or f"- optional {group}:" in (
        CONFIGS / "config.yaml").read_text()
    overrides = [f"{group}={option}" if in_defaults else f"+{group}={option}"]
    if group == "data" and option == "npz":
        overrides.append("data.path=x.npz")
    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        cfg = compose(config_name="config", overrides=overrides)
        typed = config_lib.to_typed(cfg)  # every option types (unknown keys, bad values refused)
    if group in config_lib.GROUPS:
        assert isinstance(getattr(typed, group), config_lib.GROUPS[group])


def test_default_config_is_typed():
    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        typed = config_lib.to_typed(compose(config_name="config"))
    assert typed.data.kind == "sim" and typed.breathing.mode == "exhale" and typed.train.name == "fast"
    assert typed.volunteer["name"] == "v1" and typed.sim["impedance"]["force_n"] == 5.0
    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        with pytest.raises(Exception):
            compose(config_name="config", overrides=["train.not_a_field=1"])


@pytest.mark.parametrize("override", ["mesh.fps_spacing_mm=0", "mesh.fps_spacing_mm=-1.0", "mesh.fps_k=0",
                                      "inr.dtype=float16", "train.grad_clip_norm=-1",
                                      "train.adam_eps=0", "train.keep=final", "train.ema_decay=1.0",
                                      "inr.pose_refine.radius_mm=0", "inr.pose_refine.c2f_end=2.0",
                                      "motion.grid_points=3", "motion.field_bound=0"])
def test_bad_mesh_density_is_refused_before_the_run(override):
    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        cfg = compose(config_name="config", overrides=[override])
    with pytest.raises(ValueError, match=override.split("=")[0]):
        config_lib.to_typed(cfg)


def _run(args, cwd):
    env = {**os.environ, "JAX_PLATFORMS": "cpu"}
    return subprocess.run([sys.executable, "-m", "inrjax", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)


@pytest.mark.slow  # ~40 s; the default suite runs a CLI multirun in tests/test_experiments.py (table1)
def test_cli_multirun_debug_tiny(tmp_path):
    r = _run(["--multirun", "debug=tiny", "data=synthetic", "breathing=none", "seed=0,1",
              f"hydra.sweep.dir={tmp_path}/mr"], cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    for job in ("0", "1"):
        d = tmp_path / "mr" / job
        m = json.loads((d / "metrics.json").read_text())
        assert m["frames"] == 12 and m["grid_shape"]
        for f in ("env.json", "config.json", "mesh.ply", "mesh.stl", "label_prob.nii.gz", "intensity.mha"):
            assert (d / f).stat().st_size > 0, f
        assert any((d / "checkpoints").iterdir())
    seeds = [json.loads((tmp_path / "mr" / j / "config.json").read_text())["seed"] for j in "01"]
    assert seeds == [0, 1]


def test_slurm_launcher_composes():
    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        cfg = compose(config_name="config", overrides=["hydra/launcher=slurm", "hydra.launcher.partition=gpu"],
                      return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_.endswith("SlurmLauncher")
    assert launcher.gpus_per_node == 1 and launcher.partition == "gpu"


@pytest.mark.parametrize("volunteer", ["v1", "v2", "random"])
@pytest.mark.parametrize("mode", ["free", "breath_hold"])
def test_sim_main_config_composes(volunteer, mode):
    from sim.anatomy import presets
    from sim.robot import config as rc

    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        cfg = compose(config_name="sim_main", overrides=[f"volunteer={volunteer}", f"mode={mode}"])
    from omegaconf import OmegaConf

    preset = presets.Preset.from_dict(OmegaConf.to_container(cfg.volunteer))
    assert preset.name == volunteer
    rcfg = rc.RolloutConfig.from_dict(OmegaConf.to_container(cfg.sim))
    assert rcfg.impedance.force_n == 5.0 and rcfg.impedance.k_axis == 200.0  # the paper's contact


def test_world_group_defaults_to_realistic_and_takes_knobs():
    from sim.world.config import SOURCES

    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        default = config_lib.to_typed(compose(config_name="config"))
        ideal = config_lib.to_typed(compose(config_name="config", overrides=["world=ideal"]))
        one = config_lib.to_typed(compose(config_name="config",
                                          overrides=["world=tracking", "world.tracking.latency_s=0.02"]))
        with pytest.raises(config_lib.settings.SettingError, match="latency_s"):
            config_lib.to_typed(compose(config_name="config", overrides=["world.tracking.latency_s=-1"]))
    assert set(default.world.sources) == set(SOURCES) and ideal.world.sources == ()
    assert one.world.sources == ("tracking",) and one.world.tracking.latency_s == 0.02
    # a config.json written before the world existed is the ideal world's
    old = json.loads(json.dumps(config_lib.as_dict(ideal)))
    del old["world"]
    assert config_lib.to_typed(old).world.name == "ideal"


def test_pose_refinement_and_the_nonrigid_model_take_their_knobs():
    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        typed = config_lib.to_typed(compose(config_name="config", overrides=[
            "breathing=motion_nonrigid", "inr.pose_refine.enabled=true", "inr.pose_refine.smooth=2.5"]))
        with pytest.raises(Exception, match="pose_refine"):  # a typo in the nested node, refused by name
            config_lib.to_typed(compose(config_name="config", overrides=["+inr.pose_refine.smoth=1"]))
    assert typed.inr.pose_refine.enabled and typed.inr.pose_refine.smooth == 2.5 and typed.motion.nonrigid
    assert typed.breathing.mode == "motion" and config_lib.to_typed(config_lib.as_dict(typed)) == typed
