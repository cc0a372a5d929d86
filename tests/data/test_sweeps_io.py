"""A sweep round-trips through .npz exactly; damaged files fail clearly."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

from inrjax.data.sweeps import load_sweep, save_sweep
from inrjax.types import SweepError


def test_round_trip_exact(tmp_path, tiny_sweep):
    s = tiny_sweep.replace(force=np.linspace(4.5, 5.5, tiny_sweep.num_frames),
                           button=np.arange(tiny_sweep.num_frames) % 2 == 0,
                           metadata={"volunteer": "V1", "note": [1, 2]})
    path = save_sweep(s, tmp_path / "s.npz")
    r = load_sweep(path)
    for k in ("frames", "labels", "W_T_I", "P_T_I", "timestamps", "valid", "trajectory", "force", "button"):
        a, b = getattr(s, k), getattr(r, k)
        assert a.dtype == b.dtype and a.shape == b.shape, k
        assert np.array_equal(a, b), k
    assert r.geometry == s.geometry and r.num_classes == s.num_classes and r.metadata == s.metadata


def test_truncated_file(tmp_path, tiny_sweep):
    path = save_sweep(tiny_sweep, tmp_path / "s.npz")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(SweepError, match="truncated or corrupt"):
        load_sweep(path)


def test_wrong_version(tmp_path, tiny_sweep):
    path = save_sweep(tiny_sweep, tmp_path / "s.npz")
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(arrays["__meta__"].tobytes())
    meta["version"] = 99
    arrays["__meta__"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    np.savez(path, **arrays)
    with pytest.raises(SweepError, match="version 99"):
        load_sweep(path)


def test_not_a_sweep(tmp_path):
    path = tmp_path / "x.npz"
    np.savez(path, a=np.zeros(3))
    with pytest.raises(SweepError, match="missing '__meta__'"):
        load_sweep(path)
    with pytest.raises(SweepError, match="no such sweep file"):
        load_sweep(tmp_path / "missing.npz")


def test_failed_save_keeps_previous(tmp_path, tiny_sweep):
    path = save_sweep(tiny_sweep, tmp_path / "s.npz")
    before = path.read_bytes()
    bad = tiny_sweep.replace(metadata={"x": object()})  # not JSON serialisable
    with pytest.raises(TypeError):
        save_sweep(bad, path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["s.npz"]  # no temporary left behind
    assert zipfile.is_zipfile(path)


def test_pixel_mask_round_trips_and_is_checked(tmp_path):
    import pytest

    from inrjax.data import synthetic
    from inrjax.data.sweeps import load_sweep, save_sweep
    from inrjax.types import SweepError

    sweep, _ = synthetic.tube_sweep(num_frames=6, geometry=synthetic.default_geometry(16, 12))
    mask = np.zeros((12, 16), bool)
    mask[2:10, 3:13] = True
    s2 = load_sweep(save_sweep(sweep.replace(pixel_mask=mask), tmp_path / "m.npz"))
    np.testing.assert_array_equal(s2.pixel_mask, mask)
    with pytest.raises(SweepError, match=r"pixel_mask: expected bool \[12, 16\]"):
        sweep.replace(pixel_mask=mask[:, :15]).validate()
    with pytest.raises(SweepError, match="pixel_mask: no pixel"):
        sweep.replace(pixel_mask=np.zeros_like(mask)).validate()
