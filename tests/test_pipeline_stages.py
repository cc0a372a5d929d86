"""Pipeline stages on analytic sweeps: breathing gating, QC wiring, PLUS input."""

from __future__ import annotations

import numpy as np
import pytest

from inrjax import pipeline
from inrjax.config import BreathingConfig, Config, DataConfig, QcConfig
from inrjax.data.synthetic import breathing_offset_mm, default_geometry, tube_sweep


def test_exhale_gating_keeps_low_offset_frames():
    sweep, _ = tube_sweep(num_frames=120, length_mm=96.0, geometry=default_geometry(16, 16), breathing_mm=6.0,
                          frame_rate_hz=10.0, breathing_period_s=4.0)
    cfg = Config(breathing=BreathingConfig(mode="exhale", half_window_s=0.3))
    keep = pipeline.select_training_frames(cfg, sweep, np.zeros(sweep.num_frames, bool))
    offset = breathing_offset_mm(sweep.timestamps, 6.0, 4.0)
    assert 0.1 < keep.mean() < 0.3  # +-0.3 s around one minimum every 4 s
    # At the window's edge the Lujan offset is b (1 - cos^4(pi 0.3 / 4)) = 0.636 mm.
    edge = 6.0 * (1 - np.cos(np.pi * 0.3 / 4.0) ** 4)
    assert offset[keep].max() <= edge + 1e-9
    assert offset[~keep].mean() > 2.0


def test_stride_and_holdout():
    sweep, _ = tube_sweep(num_frames=30, geometry=default_geometry(16, 16))
    held = pipeline.holdout_mask(30, 4)
    keep = pipeline.select_training_frames(Config(breathing=BreathingConfig(mode="none", stride=3)), sweep, held)
    assert not (keep & held).any()
    assert keep.sum() == int(np.ceil((~held).sum() / 3))


def test_qc_flags_planted_bad_slice_and_zeroes_its_label_weight():
    sweep, _ = tube_sweep(num_frames=20, geometry=default_geometry(48, 48))
    labels = sweep.labels.copy()
    labels[10] = 0
    labels[10, 5:40, 5:40] = 1  # a leak: far too big
    train = np.ones(20, bool)
    cleaned, weight, info = pipeline.quality_check(Config(), sweep.replace(labels=labels), train)
    assert weight[10] == 0 and info["qc_flagged"] == 1 and weight.sum() == 19
    _, weight_off, _ = pipeline.quality_check(Config(qc=QcConfig(enabled=False)), sweep.replace(labels=labels), train)
    assert weight_off.all()


def test_plus_sequence_loads_as_unlabelled_sweep(shared_data):
    seq = shared_data / "plus" / "SpinePhantomFreehand.igs.mha"
    xml = shared_data / "plus" / "Config_VolumeReconstruction_SpinePhantom_NN_MEAN.xml"
    sweep, truth = pipeline.load_data(Config(data=DataConfig(kind="plus", path=str(seq), plus_config=str(xml))))
    assert sweep.num_frames == 21 and truth.sdf is None
    _, weight, info = pipeline.quality_check(Config(), sweep, sweep.valid)
    assert not weight.any() and info["labels"] is False
    with pytest.raises(ValueError, match="data.path"):
        pipeline.load_data(Config(data=DataConfig(kind="plus")))
