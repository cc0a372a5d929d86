"""The learned segmenter: checkpoint round trip, clear errors, selection from the sim config,
the tiny closed loop servoing on the shipped network's masks (default suite, ~55 s on 2
cores) and (slow) a full V1 sweep with it at the rollout's 128 px."""

import dataclasses
import pathlib

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import yaml

from sim.segmenter import learned as ls
from sim.anatomy import presets
from sim.robot import model as rb
from sim.robot import config as rc
from sim.robot import loop
from sim.robot import outputs
from sim.robot import rollout as ro
from sim.segmenter import data as sd
from sim.segmenter import metrics as sm
from sim.segmenter import train as st
from sim.imaging import ultrasound as us
from sim.segmenter.unet import UNetConfig, make_unet

CONFIGS = pathlib.Path(__file__).parents[2] / "configs"
TINY_US = us.UltrasoundConfig(width_px=32, height_px=32, n_lines=16, n_samples=64)
TINY_NET = UNetConfig(features=(4, 8), groups=2)


def _default_sim() -> dict:
    return yaml.safe_load((CONFIGS / "sim" / "default.yaml").read_text())


def test_checkpoint_round_trip(tmp_path):
    init, apply = make_unet(TINY_NET)
    params = init(jax.random.PRNGKey(0))
    ls.save(tmp_path / "ck", params, TINY_NET, TINY_US, {"command": "test"})
    unet, loaded, meta = ls.load(tmp_path / "ck")
    assert unet == TINY_NET and meta["command"] == "test" and meta["ultrasound"]["width_px"] == 32
    for a, b in zip(jax.tree_util.tree_leaves(params), jax.tree_util.tree_leaves(loaded)):
        np.testing.assert_array_equal(np.asarray(a), b)
    # the segment function is the thresholded softmax of the net, 0 outside the fan
    seg = ls.make_segment(ls.LearnedSegmenterConfig(checkpoint=str(tmp_path / "ck")), TINY_US)
    img = jax.random.uniform(jax.random.PRNGKey(1), (32, 32)).at[:4].set(0.0)
    expect = (jax.nn.softmax(apply(params, img[None])[0], -1)[..., 1] > 0.5) & (img > 0)
    np.testing.assert_array_equal(np.asarray(seg(None, img, None)), np.asarray(expect).astype(np.int32))


def test_invalid_checkpoint_paths_give_clear_errors(tmp_path):
    with pytest.raises(ls.CheckpointError, match="does not exist.*train_segmenter"):
        ls.load(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ls.CheckpointError, match="not a readable learned segmenter checkpoint"):
        ls.load(tmp_path / "empty")
    d = _default_sim()
    d["segmenter"].update(kind="learned", checkpoint=str(tmp_path / "nope"))
    with pytest.raises(ls.CheckpointError, match=str(tmp_path / "nope")):
        loop.make_rollout(rc.RolloutConfig.from_dict(d))


def test_geometry_mismatch_is_refused(tmp_path):
    params = make_unet(TINY_NET)[0](jax.random.PRNGKey(0))
    ls.save(tmp_path / "ck", params, TINY_NET, TINY_US)
    with pytest.raises(ValueError, match="depth_mm"):
        ls.make_segment(ls.LearnedSegmenterConfig(str(tmp_path / "ck")), dataclasses.replace(TINY_US, depth_mm=80.0))


def test_kind_selects_the_segmenter():
    d = _default_sim()
    cfg = rc.RolloutConfig.from_dict(d)
    assert cfg.learned_segmenter is None and cfg.segmenter.drop_rate == 0.02 and cfg.segmenter_name == "emulated"
    d["segmenter"]["kind"] = "learned"
    cfg = rc.RolloutConfig.from_dict(d)
    assert cfg.learned_segmenter == ls.LearnedSegmenterConfig(checkpoint=None, threshold=0.5)
    assert cfg.learned_segmenter.path == ls.DEFAULT_CHECKPOINT
    hash(cfg)  # still a static, hashable config
    d["segmenter"]["kind"] = "magic"
    with pytest.raises(ValueError, match="emulated' or 'learned"):
        rc.RolloutConfig.from_dict(d)


def test_shipped_checkpoint_is_small_documented_and_segments_unseen_volunteers():
    size = sum(f.stat().st_size for f in ls.DEFAULT_CHECKPOINT.rglob("*") if f.is_file())
    assert size < 2_000_000
    unet, params, meta = ls.load(ls.DEFAULT_CHECKPOINT)
    # the shipped checkpoint records the command that trained it (before 2026-12-23: sim.segmenter_train)
    assert meta["command"].startswith(("python -m inrjax.app.train_segmenter", "python -m sim.segmenter_train"))
    train_seeds = set(meta["metrics"]["train_seeds"])
    assert not train_seeds & set(meta["metrics"]["eval_seeds"])
    # fresh frames of a volunteer it never saw, at the rollout's 128 px (issue: Dice >= 0.85)
    us_cfg = rc.RolloutConfig.from_dict(_default_sim()).ultrasound
    seed = 9100
    assert seed not in train_seeds
    fr = sd.simulate_frames([presets.random_preset(seed)], 12, jax.random.PRNGKey(5), us_cfg, sd.PoseConfig(lift_prob=0.0))
    prob = ls.make_probability(unet, params, (us_cfg.height_px, us_cfg.width_px))
    masks = st.predict_masks(prob, fr.image, chunk=12)
    s = sm.summarize(sm.frame_scores(masks, fr.label))
    assert s["aorta_frames"] >= 8 and s["dice_mean"] >= 0.85 and s["failed_rate"] == 0.0


# ------------------------------------------------------------------ tiny closed loop with the shipped network

# 64 px, not the 32 px of the emulated tiny sweeps: the network sees frames resampled to its
# 128 px, and at 32 px (16 scanlines) it finds the aorta in only about a quarter of them.
LOOP_US = us.UltrasoundConfig(width_px=64, height_px=64, n_lines=32, n_samples=128)
TINY = rc.RolloutConfig(n_frames=40, ultrasound=LOOP_US, learned_segmenter=ls.LearnedSegmenterConfig())


# slow (~55 s, most of it compiling the loop with the U-Net in it): the default suite runs the
# learned loop end to end in table1_learned's debug=tiny smoke test (tests/test_experiments.py);
# the full sweep's servo acceptance is test_full_v1_sweep_with_learned_segmenter below.
@pytest.mark.slow
def test_tiny_loop_servos_on_learned_masks():
    vol, breath = presets.v1().build()
    robot = rb.load_model(probe_radius_mm=LOOP_US.radius_mm)
    rollout = loop.make_rollout(TINY, robot)
    logs = jax.tree_util.tree_map(np.asarray, loop.run_host_loop(rollout, jax.random.PRNGKey(0), vol, breath))
    # the loop's masks are the network's on the loop's own images (not the truth degraded)
    seg = jax.jit(jax.vmap(lambda im: ls.make_segment(TINY.learned_segmenter, LOOP_US)(None, im, None)))
    np.testing.assert_array_equal(logs.mask, np.asarray(seg(jnp.asarray(logs.image))).astype(np.int8))
    s = outputs.summarize(logs)
    assert s["first_contact_frame"] <= 5 and s["force_within_1n"] >= 0.95
    assert s["centre_within_5mm"] >= 0.9 and s["seg_dice_mean"] >= 0.8 and s["seg_failed_rate"] == 0.0
    sw = ro.to_sweep(TINY, logs, robot).validate()
    assert sw.num_frames >= 30 and sw.metadata["segmenter"].startswith("learned:")
    np.testing.assert_array_equal(sw.labels, logs.mask[logs.keep])  # the sweep's labels are the learned masks


@pytest.mark.slow
def test_full_v1_sweep_with_learned_segmenter():
    """The issue's acceptance for the loop (~10 min on 2 cores): force 5 +- 1 N in >= 95 %
    of frames, the aorta centred within 5 mm in >= 90 %, from the hiatus past the bifurcation."""
    yml = _default_sim()
    yml["segmenter"]["kind"] = "learned"
    cfg = rc.RolloutConfig.from_dict(yml)
    vol, breath = presets.v1().build()
    key = jax.random.fold_in(jax.random.fold_in(jax.random.PRNGKey(1), 2), 0)  # as `python -m inrjax.app.sim volunteer=v1`
    sw, logs = ro.rollout_sweep(cfg, vol, breath, key)
    s = outputs.summarize(logs)
    assert s["force_within_1n"] >= 0.95 and s["centre_within_5mm"] >= 0.9 and s["stopped"]
    a, b = (np.asarray(x) for x in vol.aorta_start_end())
    y = sw.trajectory[:, 1] - rb.W_T_PATIENT_MM[1, 3]
    assert y[0] > a[1] - 5.0 and y[-1] < b[1]
