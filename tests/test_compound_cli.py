"""The ``python -m inrjax.compound`` CLI against PLUS's LN_MAXI reference volume."""

from __future__ import annotations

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
