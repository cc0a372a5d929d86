"""The ``python -m inrjax.compound`` CLI against PLUS's LN_MAXI reference volume."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from inrjax import compound

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "plus"
SEQ = DATA / "SpinePhantomFreehand.igs.mha"


@pytest.mark.skipif(not SEQ.exists(), reason=f"PLUS reference data not found at {DATA}")
def test_cli_reproduces_plus_volume_grid_and_voxels(tmp_path):
    import SimpleITK as sitk

    out = tmp_path / "vol.mha"
    cfg = DATA / "Config_VolumeReconstruction_SpinePhantom_LN_MAXI.xml"
    rc = compound.main(["--sequence", str(SEQ), "--config", str(cfg), "--out", str(out)])
    assert rc == 0 and out.exists()
    assert not list(tmp_path.glob(".vol.*"))  # atomic write left no temporary behind
    got, ref = sitk.ReadImage(str(out)), sitk.ReadImage(str(DATA / "VolumeReconstructorTestLNMAXIvolumeRef.mha"))
    assert got.GetSize() == ref.GetSize()
    np.testing.assert_allclose(got.GetOrigin(), ref.GetOrigin(), atol=1e-3)
    np.testing.assert_allclose(got.GetSpacing(), ref.GetSpacing())
    assert got.GetPixelID() == sitk.sitkUInt8
    err = np.abs(sitk.GetArrayFromImage(got).astype(int) - sitk.GetArrayFromImage(ref).astype(int))
    assert err.max() <= 2


def test_cli_errors_name_the_file(tmp_path, capsys):
    cfg = tmp_path / "c.xml"
    cfg.write_text('<PlusConfiguration><VolumeReconstruction OutputSpacing="1 1 1"/></PlusConfiguration>')
    rc = compound.main(["--sequence", str(tmp_path / "nope.igs.mha"), "--config", str(cfg), "--out", str(tmp_path / "o.mha")])
    assert rc == 2
    assert "nope.igs.mha" in capsys.readouterr().err
    assert not (tmp_path / "o.mha").exists()


def test_cli_help_runs_as_module():
    r = subprocess.run([sys.executable, "-m", "inrjax.compound", "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "--sequence" in r.stdout and "--config" in r.stdout


def _tiny_inputs(tmp_path: Path, valid: bool = True) -> tuple[Path, Path]:
    """A 3-frame 4 x 5 sequence (written by ``plus.write_sequence``) and a config for it."""
    from inrjax.data import plus
    from inrjax.types import Sweep

    P = np.diag([0.5, 0.5, 1.0, 1.0])
    W = np.stack([np.eye(4)] * 3)
    W[:, 2, 3] = np.arange(3)
    sweep = Sweep(
        frames=np.full((3, 4, 5), 0.5, np.float32), labels=np.zeros((3, 4, 5), np.int32), W_T_I=W @ P, P_T_I=P,
        timestamps=np.arange(3.0), valid=np.full(3, valid), geometry=plus.linear_geometry(P, (4, 5)),
    )
    seq = plus.write_sequence(sweep, tmp_path / "tiny.igs.mha")
    cfg = tmp_path / "tiny.xml"
    cfg.write_text('<PlusConfiguration><VolumeReconstruction OutputSpacing="0.5 0.5 1"/></PlusConfiguration>')
    return seq, cfg


def _no_reconstruction(*a, **k):
    raise AssertionError("reconstruct() ran although the output cannot be written")


def test_cli_output_path_checked_before_reconstruction(tmp_path, capsys, monkeypatch):
    seq, cfg = _tiny_inputs(tmp_path)
    monkeypatch.setattr(compound, "reconstruct", _no_reconstruction)
    afile = tmp_path / "afile.txt"
    afile.write_text("x")
    for out, why in ((afile / "vol.mha", "is a file, not a directory"), (afile / "sub" / "vol.mha", "is a file"),
                     (tmp_path, "is a directory")):
        rc = compound.main(["--sequence", str(seq), "--config", str(cfg), "--out", str(out)])
        err = capsys.readouterr().err
        assert rc == 2 and err.startswith("error: --out ") and why in err and str(out) in err
    rc = compound.main(["--sequence", str(seq), "--config", str(cfg), "--out", str(tmp_path / "v.mha"),
                        "--accumulation", str(afile / "acc.mha")])
    assert rc == 2 and "error: --accumulation" in capsys.readouterr().err
    # read-only folder: root ignores chmod 0o555, so report the folder as not writable to os.access
    ro = tmp_path / "ro"
    ro.mkdir()
    real_access = os.access
    monkeypatch.setattr(compound.os, "access", lambda p, mode: False if Path(p) == ro else real_access(p, mode))
    rc = compound.main(["--sequence", str(seq), "--config", str(cfg), "--out", str(ro / "new" / "vol.mha")])
    err = capsys.readouterr().err
    assert rc == 2 and f"folder {ro} is not writable" in err
    assert not (ro / "new").exists()


def test_cli_write_error_is_reported_and_keeps_the_old_output(tmp_path, capsys, monkeypatch):
    import SimpleITK as sitk

    seq, cfg = _tiny_inputs(tmp_path)
    out = tmp_path / "vol.mha"
    assert compound.main(["--sequence", str(seq), "--config", str(cfg), "--out", str(out)]) == 0
    capsys.readouterr()
    before = out.read_bytes()

    def denied(img, path, *a):  # a writer that gets half way, then is refused
        Path(path).write_bytes(b"partial")
        raise PermissionError(13, "Permission denied", path)

    monkeypatch.setattr(sitk, "WriteImage", denied)
    rc = compound.main(["--sequence", str(seq), "--config", str(cfg), "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and err == f"error: cannot write {out}: Permission denied\n"
    assert out.read_bytes() == before  # the earlier output survives
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tiny.igs.mha", "tiny.xml", "vol.mha"]  # no temporary left


def test_cli_refuses_a_sequence_without_valid_frames(tmp_path, capsys):
    from inrjax.data import plus

    seq, cfg = _tiny_inputs(tmp_path, valid=False)
    want = r"tiny\.igs\.mha.*ImageToReferenceTransformStatus = INVALID in 3 of 3"
    with pytest.raises(plus.NoValidFramesError, match=want):
        compound.reconstruct(seq, cfg)
    rc = compound.main(["--sequence", str(seq), "--config", str(cfg), "--out", str(tmp_path / "o.mha")])
    err = capsys.readouterr().err
    assert rc == 2 and "tiny.igs.mha" in err and "INVALID in 3 of 3 frames" in err
    assert not (tmp_path / "o.mha").exists()
