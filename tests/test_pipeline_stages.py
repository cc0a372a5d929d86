"""Pipeline stages on analytic sweeps: breathing gating, QC wiring, PLUS input."""

from __future__ import annotations

import numpy as np
import pytest

from inrjax.breathing.selection import BreathingConfig, QcConfig, holdout_mask, quality_check, select_training_frames
from inrjax.data.source import DataConfig, load_data
from inrjax.data.synthetic import breathing_offset_mm, default_geometry, tube_sweep


def test_exhale_gating_keeps_low_offset_frames():
    sweep, _ = tube_sweep(num_frames=120, length_mm=96.0, geometry=default_geometry(16, 16), breathing_mm=6.0,
                          frame_rate_hz=10.0, breathing_period_s=4.0)
    cfg = BreathingConfig(mode="exhale", half_window_s=0.3)
    keep = select_training_frames(cfg, sweep, np.zeros(sweep.num_frames, bool))
    offset = breathing_offset_mm(sweep.timestamps, 6.0, 4.0)
    assert 0.1 < keep.mean() < 0.3  # +-0.3 s around one minimum every 4 s
    # At the window's edge the Lujan offset is b (1 - cos^4(pi 0.3 / 4)) = 0.636 mm.
    edge = 6.0 * (1 - np.cos(np.pi * 0.3 / 4.0) ** 4)
    assert offset[keep].max() <= edge + 1e-9
    assert offset[~keep].mean() > 2.0


def test_stride_and_holdout():
    sweep, _ = tube_sweep(num_frames=30, geometry=default_geometry(16, 16))
    held = holdout_mask(30, 4)
    keep = select_training_frames(BreathingConfig(mode="none", stride=3), sweep, held)
    assert not (keep & held).any()
    assert keep.sum() == int(np.ceil((~held).sum() / 3))


def test_qc_flags_planted_bad_slice_and_zeroes_its_label_weight():
    sweep, _ = tube_sweep(num_frames=20, geometry=default_geometry(48, 48))
    labels = sweep.labels.copy()
    labels[10] = 0
    labels[10, 5:40, 5:40] = 1  # a leak: far too big
    train = np.ones(20, bool)
    cleaned, weight, info = quality_check(QcConfig(), sweep.replace(labels=labels), train)
    assert weight[10] == 0 and info["qc_flagged"] == 1 and weight.sum() == 19
    _, weight_off, _ = quality_check(QcConfig(enabled=False), sweep.replace(labels=labels), train)
    assert weight_off.all()


def test_plus_sequence_loads_as_unlabelled_sweep(shared_data):
    seq = shared_data / "plus" / "SpinePhantomFreehand.igs.mha"
    xml = shared_data / "plus" / "Config_VolumeReconstruction_SpinePhantom_NN_MEAN.xml"
    sweep, truth = load_data(DataConfig(kind="plus", path=str(seq), plus_config=str(xml)))
    assert sweep.num_frames == 21 and truth.sdf is None
    _, weight, info = quality_check(QcConfig(), sweep, sweep.valid)
    assert not weight.any() and info["labels"] is False
    with pytest.raises(ValueError, match="data.path"):
        load_data(DataConfig(kind="plus"))


def test_seed_ensemble_meshes_the_mean_probability(tmp_path):
    # Two seeds of a straight tube of radius 10 mm, one 1 mm too wide and one 1 mm too narrow
    # (soft walls, 1 mm scale): their mean probability crosses 0.5 at the true wall, so the
    # ensemble's volume is right where each seed's is off by about +-20 %.
    from inrjax.mesh.cubes import marching_cubes
    from inrjax.mesh import LabelVolume
    from inrjax.grid import Grid
    from inrjax.mesh.extract import MeshConfig
    from inrjax.metrics.scoring import MetricsConfig, score_methods

    mesh_cfg, cfg = MeshConfig(method="cubes"), MetricsConfig()
    grid = Grid(origin_mm=(-16.0, 0.0, -16.0), spacing_mm=(0.5, 0.5, 0.5), shape=(65, 121, 65))
    x, y, z = (np.arange(n) * 0.5 + o for n, o in zip(grid.shape, grid.origin_mm))
    X, Y, Z = np.meshgrid(x, y, z, indexing="ij")
    r = np.hypot(X, Z)
    inside_y = (Y > 2.0) & (Y < 58.0)
    prob = lambda radius: np.where(inside_y, 1 / (1 + np.exp((r - radius) / 0.5)), 0.0).astype(np.float32)  # noqa: E731
    truth, _ = marching_cubes(LabelVolume(prob(10.0), np.array(grid.origin_mm), np.array(grid.spacing_mm), 1))
    res, meshes = score_methods(mesh_cfg, cfg, grid, [prob(11.0), prob(9.0)], None, truth, 20.0)
    ens, seeds = res["methods"]["inr_ensemble"], res["inr_seeds"]
    assert [round(s["volume_change"], 1) for s in seeds] == [0.2, -0.2]
    assert abs(ens["volume_change"]) < 0.01 and abs(ens["diameter_error_mm"]) < 0.1
    assert set(meshes) == {"mesh", "mesh_ensemble"}
    # Areas 121 and 81 against the mean's 100 (pi r^2 units): Dice 2*100/221 and 2*81/181.
    np.testing.assert_allclose(res["seed_agreement_dice"], [200 / 221, 162 / 181], atol=0.01)
    one, _ = score_methods(mesh_cfg, cfg, grid, [prob(11.0)], None, truth, 20.0)
    assert "inr_ensemble" not in one["methods"]
