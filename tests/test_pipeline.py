"""The main job on its default (the analytic tube): the `fast` fit recovers the truth."""

from __future__ import annotations

import json

import numpy as np
import pytest
import SimpleITK as sitk
from hydra import compose, initialize_config_dir

from inrjax.app import config as config_lib
from inrjax.app import run as run_lib
from inrjax.baselines.labels import BaselineConfig, compounded_probability, compounding_factors
from inrjax.data.synthetic import TubePhantom

from test_configs import CONFIGS


def test_default_job_recovers_tube(tmp_path):
    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        cfg = config_lib.to_typed(compose(config_name="config", overrides=[
            "progress=false", "data=synthetic", "breathing=none"]))
    metrics = run_lib.run(cfg, tmp_path)
    # Issue 2, item 9: radius within 0.5 mm from the label field, PSNR >= 25 dB on held-out slices.
    assert metrics["radius_error_mm"] < 0.5, metrics
    assert metrics["holdout_psnr_db"] >= 25.0, metrics
    assert metrics["holdout_dice"] > 0.9, metrics
    assert json.loads((tmp_path / "metrics.json").read_text())["radius_error_mm"] == metrics["radius_error_mm"]

    # The label volume overlays the world: voxels the field calls aorta lie inside the true tube.
    img = sitk.ReadImage(str(tmp_path / "label_prob.nii.gz"))
    arr = sitk.GetArrayFromImage(img)  # [Z, Y, X]
    zyx = np.argwhere(arr > 0.5)
    pts = np.array([img.TransformIndexToPhysicalPoint((int(i), int(j), int(k))) for k, j, i in zyx[::50]])
    sd = TubePhantom().signed_distance(pts)
    assert np.mean(sd < 1.0) > 0.98


def test_label_head_check_flags_a_fit_stuck_at_the_class_prior():
    from inrjax.inr.diagnostics import label_head_check

    labels = np.zeros((4, 10, 10), np.int32)
    labels[:, 4:6, 4:9] = 1  # 10 % foreground
    fan = np.ones((10, 10), bool)
    train, sw = np.ones(4, bool), np.ones(4, np.float32)
    prior = -(0.1 * np.log(0.1) + 0.9 * np.log(0.9))
    stuck = label_head_check([{"ce": prior * 1.01}], labels, train, sw, fan)
    assert stuck["label_collapsed"] and stuck["label_prior_ce"] == pytest.approx(prior)
    assert not label_head_check([{"ce": 0.2 * prior}], labels, train, sw, fan)["label_collapsed"]
    assert label_head_check([], labels, train, sw, fan) == {}


def test_compounding_factors_keep_the_grid_at_least_half_a_pixel():
    assert compounding_factors((1.0, 1.0, 1.0), 1.35) == (1, 1, 1)
    assert compounding_factors((0.5, 0.5, 0.5), 1.35) == (2, 2, 2)  # -> 1.0 mm
    assert compounding_factors((0.3, 0.6, 0.675), 1.35) == (3, 2, 1)  # 0.9, 1.2, 0.675 mm


def test_compounding_on_a_grid_finer_than_the_pixels_stays_whole():
    """Frames 3.2 mm apart with 1.75 mm pixels on a 0.4 mm grid: pasted straight into the grid,
    too few voxels are hit for hole filling to close the gaps and the tube falls apart; on the
    coarser multiple (0.8 mm), interpolated back, it matches the analytic tube."""
    from inrjax.data.synthetic import tube_sweep
    from inrjax.grid import Grid

    sweep, tube = tube_sweep(num_frames=16, length_mm=48.0)
    grid = Grid.covering((-16.0, 10.0, -58.0), (16.0, 38.0, -32.0), 0.4)
    truth = tube.signed_distance(grid.voxel_centres(np.arange(grid.num_voxels)).reshape(grid.shape + (3,))) < 0

    def dice(coarsen: bool) -> tuple[float, float]:
        cfg = BaselineConfig(coarsen_to_pixels=coarsen)
        prob = compounded_probability(cfg, sweep, sweep.labels, np.ones(16, bool), grid)
        assert prob.shape == grid.shape
        pred = prob > 0.5
        return 2 * (pred & truth).sum() / (pred.sum() + truth.sum()), pred.sum() / truth.sum()

    d, vol = dice(True)
    assert d > 0.95 and abs(vol - 1) < 0.05, (d, vol)
    assert dice(False)[0] < 0.5  # the failure this avoids


def test_finished_run_is_sampled_again_from_its_checkpoint_without_training(tmp_path):
    """``resume_from=<run> sampling.supersample=2`` restores the last chunk, trains nothing, and
    says so in metrics.json; the field is the same fit read at another sampling."""
    from experiments.results import find_runs
    from experiments.tables import run_facts

    base = ["debug=tiny", "progress=false", "data=synthetic", "breathing=none", "checkpoint=true",
            "sampling.write_nifti=false", "sampling.write_mha=false"]
    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        first = config_lib.to_typed(compose(config_name="config", overrides=base))
        again = config_lib.to_typed(compose(config_name="config", overrides=[
            *base, f"resume_from={tmp_path / 'a'}", "sampling.supersample=2"]))
    a = run_lib.run(first, tmp_path / "a")
    b = run_lib.run(again, tmp_path / "b")
    chunks = len(json.loads((tmp_path / "a" / "history.json").read_text()))
    assert "resumed_after_chunk" not in a
    assert b["resumed_after_chunk"] == chunks and b["resumed_from"] == str(tmp_path / "a" / "checkpoints")
    assert b["final_loss"] == a["final_loss"]  # the same parameters: the restored history, no new step
    assert not (tmp_path / "b" / "checkpoints").exists()  # saved to the run it resumed, nothing new
    pa, pb = (np.load(tmp_path / d / "fields.npz")["inr"] for d in "ab")
    assert pa.shape == pb.shape and not np.array_equal(pa, pb)
    assert np.mean(np.abs(pa - pb)) < 0.05  # partial volume moves the wall's voxels only
    facts = run_facts(find_runs(tmp_path))
    assert facts.startswith("2 jobs") and "1 resumed from checkpoints" in facts
