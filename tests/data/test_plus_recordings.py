"""PLUS recordings as training data: the config's fan and clip rectangle as the INR's pixels, masks from a
second sequence or label images, and `.seq.nrrd` / `.igs.mha` round trips that read back exactly."""

from __future__ import annotations

import numpy as np
import pytest

from inrjax.baselines.compounding import CompoundingOptions, pixel_mask
from inrjax.data import calibration, plus
from inrjax.data.source import DataConfig, load_data
from inrjax.inr.data import make_fit_data
from inrjax.types import SweepError
from tests.data.test_plus import CFG_NN, SPINE, _tiny_fields, _write_mha, needs_data

FAN = ('<PlusConfiguration version="2.1"><CoordinateDefinitions>'
       '<Transform From="Image" To="Probe" Matrix="0.5 0 0 0 0 0.5 0 0 0 0 1 0 0 0 0 1"/></CoordinateDefinitions>'
       '<VolumeReconstruction OutputSpacing="1 1 1" ClipRectangleOrigin="2 0" ClipRectangleSize="36 30" '
       'FanAnglesDeg="-30 30" FanOriginPixel="20 -4" FanRadiusStartPixel="6" FanRadiusStopPixel="30"/></PlusConfiguration>')


def _fan_recording(tmp_path, n=4, h=32, w=40):
    frames = np.random.default_rng(0).integers(1, 256, (n, h, w)).astype(np.uint8)
    seq = tmp_path / "fan.igs.mha"
    _write_mha(seq, frames, _tiny_fields(n))
    cfg = tmp_path / "fan.xml"
    cfg.write_text(FAN)
    return seq, cfg, frames


def test_config_fan_and_clip_are_the_inr_training_pixels(tmp_path):
    seq, cfg, _ = _fan_recording(tmp_path)
    sweep = plus.read_plus_sweep(seq, cfg)
    want = pixel_mask((32, 40), CompoundingOptions(clip_rectangle_origin=(2, 0), clip_rectangle_size=(36, 30),
                                                   fan_angles_deg=(-30, 30), fan_origin_px=(20, -4),
                                                   fan_radius_start_px=6, fan_radius_stop_px=30))
    np.testing.assert_array_equal(sweep.pixel_mask, want)
    # by the geometry of the fan: apex (20, -4); the axis at 15 px is inside, a top corner and the far
    # corners (beyond 30 px or 30 deg) are not, nor the columns left of the clip rectangle
    assert want[11, 20] and not want[0, 0] and not want[31, 39] and not want[15, 1]
    data = make_fit_data(sweep.validate(require_labels=False))
    assert int(data.num_pixels) == want.sum() < want.size
    trained = np.asarray(data.pixel_table)[: int(data.num_pixels)]
    np.testing.assert_array_equal(np.sort(trained), np.flatnonzero(want.reshape(-1)))
    np.testing.assert_array_equal(calibration.data_mask(sweep), want)


def test_masks_from_a_second_sequence_and_from_label_images(tmp_path):
    import imageio.v3 as iio

    seq, cfg, frames = _fan_recording(tmp_path)
    masks = np.zeros_like(frames)
    masks[:, 10:20, 15:25] = 255
    mseq = tmp_path / "masks.igs.mha"
    _write_mha(mseq, masks, _tiny_fields(len(frames)))
    sweep, _ = load_data(DataConfig(kind="plus", path=str(seq), plus_config=str(cfg), masks=str(mseq)))
    np.testing.assert_array_equal(sweep.labels, (masks > 0).astype(np.int32))
    folder = tmp_path / "labels"
    folder.mkdir()
    for i, m in enumerate(masks):
        iio.imwrite(folder / f"{i}.png", m)
    sweep2, _ = load_data(DataConfig(kind="plus", path=str(seq), plus_config=str(cfg), masks=str(folder)))
    np.testing.assert_array_equal(sweep2.labels, sweep.labels)
    iio.imwrite(folder / "9.png", masks[0][:, :30])
    with pytest.raises(SweepError, match="9.png"):
        load_data(DataConfig(kind="plus", path=str(seq), plus_config=str(cfg), masks=str(folder)))
    (folder / "9.png").unlink()
    (folder / "3.png").unlink()
    with pytest.raises(SweepError, match="labels.*masks of shape"):
        load_data(DataConfig(kind="plus", path=str(seq), plus_config=str(cfg), masks=str(folder)))


@needs_data
@pytest.mark.parametrize("suffix", ["seq.nrrd", "igs.mha"])
def test_spine_sweep_round_trips_exactly(tmp_path, suffix):
    s1 = plus.read_plus_sweep(SPINE, CFG_NN)
    s2 = plus.read_plus_sweep(plus.write_sequence(s1, tmp_path / f"spine.{suffix}"))
    for key in ("frames", "W_T_I", "P_T_I", "timestamps", "valid"):
        np.testing.assert_array_equal(getattr(s2, key), getattr(s1, key), err_msg=key)


def test_nrrd_round_trip_with_invalid_frames_and_refused_suffix(tmp_path):
    seq, cfg, frames = _fan_recording(tmp_path)
    s1 = plus.read_plus_sweep(seq, cfg)
    s1 = s1.replace(valid=np.array([True, False, True, True]))
    for compress in (True, False):
        p = plus.write_sequence(s1, tmp_path / f"x{int(compress)}.seq.nrrd", compress=compress)
        s2 = plus.read_plus_sweep(p)
        np.testing.assert_array_equal(plus.frames_to_uint8(s2.frames), frames)
        np.testing.assert_array_equal(s2.W_T_I[s2.valid], s1.W_T_I[s1.valid])
        np.testing.assert_array_equal(s2.valid, s1.valid)
    with pytest.raises(SweepError, match=r"x\.seq\.png.*\.seq\.nrrd"):
        plus.write_sequence(s1, tmp_path / "x.seq.png")
    assert not (tmp_path / "x.seq.png").exists()
    p = tmp_path / "x1.seq.nrrd"
    p.write_bytes(p.read_bytes()[:-40])
    with pytest.raises(SweepError, match="x1.seq.nrrd"):
        plus.read_sequence(p)
