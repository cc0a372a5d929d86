"""The simulated-sweep cache: a hit returns the stored sweep, a corrupt entry is simulated again."""

from __future__ import annotations

import numpy as np

from inrjax.data.cache import cache_key, cached_sweep


def test_hit_miss_and_corrupt_entry(tmp_path, tiny_sweep):
    calls = []

    def make():
        calls.append(1)
        return tiny_sweep

    key = cache_key({"volunteer": {"name": "v1"}, "sim": {"n_frames": 12}}, "code-a")
    s1, hit1 = cached_sweep(tmp_path, key, make)
    s2, hit2 = cached_sweep(tmp_path, key, make)
    assert (hit1, hit2) == (False, True) and len(calls) == 1
    np.testing.assert_array_equal(s2.frames, tiny_sweep.frames)
    np.testing.assert_array_equal(s2.W_T_I, tiny_sweep.W_T_I)
    (tmp_path / f"sweep-{key}.npz").write_bytes(b"not a sweep")
    s3, hit3 = cached_sweep(tmp_path, key, make)
    assert not hit3 and len(calls) == 2
    np.testing.assert_array_equal(s3.labels, tiny_sweep.labels)
    assert cached_sweep(None, key, make)[1] is False and len(calls) == 3  # no cache dir: always simulate


def test_key_follows_inputs_and_code():
    base = cache_key({"volunteer": {"name": "v1"}, "sim": {"n_frames": 400}}, "code-a")
    assert base == cache_key({"sim": {"n_frames": 400}, "volunteer": {"name": "v1"}}, "code-a")  # order-free
    assert base != cache_key({"volunteer": {"name": "v2"}, "sim": {"n_frames": 400}}, "code-a")
    assert base != cache_key({"volunteer": {"name": "v1"}, "sim": {"n_frames": 800}}, "code-a")
    assert base != cache_key({"volunteer": {"name": "v1"}, "sim": {"n_frames": 400}}, "code-b")
