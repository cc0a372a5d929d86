"""PLUS sequence / config I/O: real PLUS files, round trips, statuses, damaged files."""

from __future__ import annotations

import gzip
import zlib
from pathlib import Path

import numpy as np
import pytest

from inrjax.data import plus
from inrjax.types import SweepError

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "plus"
SPINE = DATA / "SpinePhantomFreehand.igs.mha"
CFG_NN = DATA / "Config_VolumeReconstruction_SpinePhantom_NN_MEAN.xml"
BK = DATA / "BkCurvilinearScanConvertedData.igs.mha"

needs_data = pytest.mark.skipif(not SPINE.exists(), reason=f"PLUS reference data not found at {DATA}")


def _raw_header(path: Path) -> dict[str, str]:
    """Independent header parse (plain text lines up to ElementDataFile)."""
    out = {}
    with open(path, "rb") as f:
        for line in f:
            k, v = line.decode("latin-1").split("=", 1)
            out[k.strip()] = v.strip()
            if k.strip() == "ElementDataFile":
                return out
    return out


def _write_mha(path: Path, frames: np.ndarray, frame_fields: list[dict[str, str]], orientation="MF", compress=True):
    n, h, w = frames.shape
    payload = zlib.compress(frames.tobytes()) if compress else frames.tobytes()
    lines = [
        "ObjectType = Image", "NDims = 3", "BinaryData = True", "BinaryDataByteOrderMSB = False",
        f"CompressedData = {compress}", *( [f"CompressedDataSize = {len(payload)}"] if compress else []),
        f"DimSize = {w} {h} {n}", "ElementSpacing = 1 1 1", "ElementType = MET_UCHAR",
        "Kinds = domain domain list", f"UltrasoundImageOrientation = {orientation}",
    ]
    for i, f in enumerate(frame_fields):
        lines += [f"Seq_Frame{i:04d}_{k} = {v}" for k, v in f.items()]
    lines.append("ElementDataFile = LOCAL")
    path.write_bytes(("\n".join(lines) + "\n").encode() + payload)


def _mat(T) -> str:
    return " ".join(str(float(v)) for v in np.asarray(T).reshape(-1))


def _tiny_fields(n, status=None):
    """Per-frame fields: ImageToProbe scale 0.5 mm/px, probe translated along z by i mm."""
    I2P = np.diag([0.5, 0.5, 1.0, 1.0])
    out = []
    for i in range(n):
        P2R = np.eye(4)
        P2R[2, 3] = float(i)
        out.append({
            "ImageToProbeTransform": _mat(I2P), "ImageToProbeTransformStatus": "OK",
            "ProbeToReferenceTransform": _mat(P2R),
            "ProbeToReferenceTransformStatus": (status or {}).get(i, "OK"),
            "Timestamp": str(10.0 + 0.1 * i), "ImageStatus": "OK",
        })
    return out


@needs_data
def test_spine_sequence_frames_transforms_and_image_to_reference():
    seq = plus.read_sequence(SPINE)
    assert seq.frames.shape == (21, 616, 820) and seq.frames.dtype == np.uint8
    assert seq.orientation == "MFA"
    assert {"ProbeToTracker", "ReferenceToTracker", "StylusToTracker"} <= set(seq.transforms)
    assert np.all(np.diff(seq.timestamps) > 0) and seq.timestamps[0] == pytest.approx(215.102186)
    cfg = plus.read_plus_config(CFG_NN)
    I2P = cfg.coordinate_definitions[("Image", "Probe")]
    assert I2P[0, 3] == pytest.approx(15.3978) and I2P[2, 2] == pytest.approx(0.0803604)
    assert cfg.volume_reconstruction["CompoundingMode"] == "MEAN"
    assert cfg.hole_filling[0]["Type"] == "STICK"
    sweep = plus.sweep_from_sequence(seq, cfg)
    hdr = _raw_header(SPINE)
    for i in (0, 20):
        p2t = np.array(hdr[f"Seq_Frame{i:04d}_ProbeToTrackerTransform"].split(), float).reshape(4, 4)
        r2t = np.array(hdr[f"Seq_Frame{i:04d}_ReferenceToTrackerTransform"].split(), float).reshape(4, 4)
        np.testing.assert_allclose(sweep.W_T_I[i], np.linalg.inv(r2t) @ p2t @ I2P, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(sweep.P_T_I, I2P)
    assert sweep.valid.all() and sweep.frames.dtype == np.float32
    assert sweep.frames.max() <= 1.0 and (sweep.labels == 0).all()
    np.testing.assert_array_equal(plus.frames_to_uint8(sweep.frames), seq.frames)  # reversible scaling
    sweep.validate(require_labels=False)
    with pytest.raises(SweepError, match="labels"):
        sweep.validate(require_labels=True)
    g = sweep.geometry
    assert (g.kind, g.width_px, g.height_px) == ("linear", 820, 616)
    assert g.width_mm == pytest.approx(819 * np.linalg.norm(I2P[:3, 0]))


@needs_data
def test_bk_curvilinear_single_frame_loads_and_lacks_a_probe_chain():
    seq = plus.read_sequence(BK)
    assert seq.frames.shape == (1, 400, 600)
    assert seq.transform_ok["ReferenceToTracker"].all()
    assert int(seq.frames.max()) > 0
    with pytest.raises(SweepError, match="no chain of transforms from Image to Reference"):
        plus.sweep_from_sequence(seq)


def test_invalid_status_frames_are_marked_not_used(tmp_path):
    frames = np.arange(3 * 4 * 5, dtype=np.uint8).reshape(3, 4, 5)
    f = tmp_path / "s.igs.mha"
    _write_mha(f, frames, _tiny_fields(3, status={1: "INVALID"}))
    seq = plus.read_sequence(f)
    np.testing.assert_array_equal(seq.transform_ok["ProbeToReference"], [True, False, True])
    sweep = plus.sweep_from_sequence(seq)
    np.testing.assert_array_equal(sweep.valid, [True, False, True])
    assert sweep.W_T_I[2][2, 3] == pytest.approx(2.0)
    np.testing.assert_allclose(sweep.W_T_I[0] @ [4, 3, 0, 1], [2.0, 1.5, 0.0, 1.0])


def test_orientation_uf_is_flipped_to_mf(tmp_path):
    frames = np.arange(2 * 3 * 4, dtype=np.uint8).reshape(2, 3, 4)
    f = tmp_path / "uf.igs.mha"
    _write_mha(f, frames, _tiny_fields(2), orientation="UF", compress=False)
    np.testing.assert_array_equal(plus.read_sequence(f).frames, frames[:, :, ::-1])
    _write_mha(f, frames, _tiny_fields(2), orientation="MN")
    np.testing.assert_array_equal(plus.read_sequence(f).frames, frames[:, ::-1, :])


def test_round_trip_write_read(tmp_path):
    frames = (np.random.default_rng(0).integers(0, 256, (4, 6, 7))).astype(np.uint8)
    f = tmp_path / "a.igs.mha"
    _write_mha(f, frames, _tiny_fields(4, status={3: "INVALID"}))
    s1 = plus.read_plus_sweep(f)
    out = plus.write_sequence(s1, tmp_path / "b.igs.mha")
    s2 = plus.read_plus_sweep(out)
    np.testing.assert_array_equal(s2.frames, s1.frames)
    np.testing.assert_array_equal(s2.W_T_I, s1.W_T_I)
    np.testing.assert_array_equal(s2.P_T_I, s1.P_T_I)
    np.testing.assert_array_equal(s2.timestamps, s1.timestamps)
    np.testing.assert_array_equal(s2.valid, [True, True, True, False])
    hdr = _raw_header(out)  # fields as PLUS writes them
    assert hdr["Kinds"] == "domain domain list" and hdr["UltrasoundImageOrientation"] == "MFA"
    assert hdr["DimSize"] == "7 6 4" and hdr["Seq_Frame0003_ImageToReferenceTransformStatus"] == "INVALID"
    raw = plus.write_sequence(s1, tmp_path / "c.seq.mha", compress=False)
    np.testing.assert_array_equal(plus.read_plus_sweep(raw).frames, s1.frames)


@needs_data
def test_spine_round_trip_keeps_poses(tmp_path):
    s1 = plus.read_plus_sweep(SPINE, CFG_NN).select(np.arange(3))
    s2 = plus.read_plus_sweep(plus.write_sequence(s1, tmp_path / "spine3.igs.mha"))
    np.testing.assert_array_equal(plus.frames_to_uint8(s2.frames), plus.frames_to_uint8(s1.frames))
    np.testing.assert_array_equal(s2.W_T_I, s1.W_T_I)


def test_seq_nrrd_gzip(tmp_path):
    frames = np.arange(2 * 3 * 4, dtype=np.uint8).reshape(2, 3, 4)
    fields = _tiny_fields(2)
    hdr = ["NRRD0004", "type: unsigned char", "dimension: 3", "sizes: 4 3 2", "kinds: domain domain list",
           "encoding: gzip", "UltrasoundImageOrientation:=MF"]
    hdr += [f"Seq_Frame{i:04d}_{k}:={v}" for i, f in enumerate(fields) for k, v in f.items()]
    p = tmp_path / "x.seq.nrrd"
    p.write_bytes(("\n".join(hdr) + "\n\n").encode() + gzip.compress(frames.tobytes()))
    s = plus.read_plus_sweep(p)
    np.testing.assert_array_equal(plus.frames_to_uint8(s.frames), frames)
    assert s.W_T_I[1][2, 3] == pytest.approx(1.0)
    p.write_bytes(p.read_bytes()[:-10])
    with pytest.raises(SweepError, match="x.seq.nrrd"):
        plus.read_sequence(p)


def test_truncated_and_corrupt_files_raise_clear_errors(tmp_path):
    frames = np.random.default_rng(1).integers(0, 256, (3, 8, 9)).astype(np.uint8)
    good = tmp_path / "good.igs.mha"
    _write_mha(good, frames, _tiny_fields(3))
    blob = good.read_bytes()
    cut = tmp_path / "cut.igs.mha"
    cut.write_bytes(blob[: len(blob) - 20])
    with pytest.raises(SweepError, match=r"cut\.igs\.mha.*truncated"):
        plus.read_sequence(cut)
    bad = tmp_path / "bad.igs.mha"
    hdr_end = blob.index(b"ElementDataFile = LOCAL\n") + len(b"ElementDataFile = LOCAL\n")
    bad.write_bytes(blob[:hdr_end] + bytes(len(blob) - hdr_end))  # zeroed zlib stream
    with pytest.raises(SweepError, match=r"bad\.igs\.mha"):
        plus.read_sequence(bad)
    raw = tmp_path / "raw.igs.mha"
    _write_mha(raw, frames, _tiny_fields(3), compress=False)
    raw.write_bytes(raw.read_bytes()[:-5])
    with pytest.raises(SweepError, match=r"raw\.igs\.mha: truncated"):
        plus.read_sequence(raw)
    head = tmp_path / "head.igs.mha"
    head.write_bytes(blob[:200])
    with pytest.raises(SweepError, match="head.igs.mha"):
        plus.read_sequence(head)
    with pytest.raises(SweepError, match="no such"):
        plus.read_sequence(tmp_path / "missing.igs.mha")
    fields = _tiny_fields(3)
    fields[1]["ProbeToReferenceTransform"] = "1 0 0"
    odd = tmp_path / "odd.igs.mha"
    _write_mha(odd, frames, fields)
    with pytest.raises(SweepError, match="frame 1 field ProbeToReferenceTransform"):
        plus.read_sequence(odd)


def _written_sweep(tmp_path: Path, valid: bool, n: int = 3) -> Path:
    """A sequence written by ``plus.write_sequence``: 4 x 5 frames, probe 1 mm apart in z."""
    from inrjax.types import Sweep

    P = np.diag([0.5, 0.5, 1.0, 1.0])
    W = np.stack([np.eye(4)] * n)
    W[:, 2, 3] = np.arange(n)
    sweep = Sweep(
        frames=np.full((n, 4, 5), 0.5, np.float32), labels=np.zeros((n, 4, 5), np.int32), W_T_I=W @ P, P_T_I=P,
        timestamps=10.0 + 0.1 * np.arange(n), valid=np.full(n, valid), geometry=plus.linear_geometry(P, (4, 5)),
    )
    return plus.write_sequence(sweep, tmp_path / f"{'ok' if valid else 'bad'}.igs.mha")


def test_all_frames_invalid_transform_is_refused(tmp_path):
    f = _written_sweep(tmp_path, valid=False)
    assert plus.read_sequence(f).transform_ok["ImageToReference"].tolist() == [False] * 3
    with pytest.raises(plus.NoValidFramesError) as e:
        plus.read_plus_sweep(f)
    msg = str(e.value)
    assert str(f) in msg and "all 3 are INVALID" in msg
    assert "ImageToReferenceTransformStatus = INVALID in 3 of 3 frames" in msg
    assert isinstance(e.value, SweepError)


def test_all_frames_image_status_invalid_is_refused(tmp_path):
    f = _written_sweep(tmp_path, valid=True)
    blob = f.read_bytes()
    end = blob.index(b"ElementDataFile = LOCAL\n")
    f.write_bytes(blob[:end].replace(b"_ImageStatus = OK", b"_ImageStatus = INVALID") + blob[end:])
    assert plus.read_sequence(f).image_ok.tolist() == [False] * 3
    with pytest.raises(plus.NoValidFramesError, match=r"ok\.igs\.mha.*ImageStatus = INVALID in 3 of 3 frames"):
        plus.read_plus_sweep(f)
    fields = _tiny_fields(2, status={0: "INVALID"})  # frame 0: transform INVALID, frame 1: image not OK
    fields[1]["ImageStatus"] = "CORRUPTED"
    mixed = tmp_path / "mixed.igs.mha"
    _write_mha(mixed, np.zeros((2, 3, 4), np.uint8), fields)
    with pytest.raises(plus.NoValidFramesError) as e:
        plus.read_plus_sweep(mixed)
    assert "ProbeToReferenceTransformStatus = INVALID in 1 of 2 frames" in str(e.value)
    assert "ImageStatus = CORRUPTED in 1 of 2 frames" in str(e.value)
    fields[1]["ImageStatus"] = "OK"  # one usable frame: accepted
    _write_mha(mixed, np.zeros((2, 3, 4), np.uint8), fields)
    assert plus.read_plus_sweep(mixed).valid.tolist() == [False, True]
