"""The training job: its Hydra config composes into what ``run`` reads, and (slow) a tiny
end-to-end run writes a checkpoint the loop can load and scores both segmenters."""

import json
import pathlib

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from sim.segmenter import learned as ls
from sim.robot import config as rc
from sim.segmenter import data as sd
from sim.segmenter import train as st
from sim.segmenter.unet import UNetConfig

CONFIGS = pathlib.Path(__file__).parents[2] / "configs"


def _compose(overrides=()):
    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        return OmegaConf.to_container(compose(config_name="train_segmenter", overrides=list(overrides)), resolve=True)


def test_config_composes_into_typed_settings():
    cfg = _compose()
    rcfg = rc.RolloutConfig.from_dict(cfg["sim"])
    assert rcfg.ultrasound.width_px == 128 and rcfg.learned_segmenter is None  # frames as the robot takes them
    UNetConfig.from_dict(cfg["model"])
    st.TrainConfig.from_dict(cfg["train"])
    sd.AugmentConfig.from_dict(cfg["augment"])
    sd.PoseConfig.from_dict(cfg["data"]["poses"])
    seeds = {k: set(range(v["start"], v["start"] + v["count"])) for k, v in cfg["data"].items() if k.endswith("_seeds")}
    assert not seeds["train_seeds"] & (seeds["eval_seeds"] | {1, 2})  # V1 / V2 are seeds 1 and 2


def test_overlapping_seeds_are_refused(tmp_path):
    cfg = _compose(["data.eval_seeds.start=1000"])
    with pytest.raises(ValueError, match="both training and held-out"):
        st.run(cfg, tmp_path, log=lambda *_: None)


@pytest.mark.slow
def test_tiny_job_end_to_end(tmp_path):
    cfg = _compose([
        "sim.ultrasound.width_px=32", "sim.ultrasound.height_px=32", "sim.ultrasound.n_lines=16",
        "sim.ultrasound.n_samples=64", "sim.segmenter.jitter_px=0", "data.train_seeds.count=2",
        "data.eval_seeds.count=1", "data.frames_per_volunteer=16", "data.eval_frames_per_volunteer=8",
        "model.features=[4,8]", "train.steps=40", "train.steps_per_chunk=20", "data.cache_dir=null",
    ])
    m = st.run(cfg, tmp_path, log=lambda *_: None)
    assert json.loads((tmp_path / "metrics.json").read_text())["train_frames"] == 32
    assert set(m["scores"]) == {"held_out", "v1", "v2"}
    assert m["scores"]["v1"]["emulated"]["dice_mean"] > 0.6  # the emulated one degrades the truth a little
    unet, _, meta = ls.load(tmp_path / "checkpoint")
    assert unet.features == (4, 8) and meta["metrics"]["train_s"] > 0
