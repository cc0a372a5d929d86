"""A cohort sharded over 4 (forced host) devices equals the one-device cohort fit."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path


def test_sharded_cohort_equals_single_device():
    env = {**os.environ, "JAX_PLATFORMS": "cpu"}
    r = subprocess.run([sys.executable, str(Path(__file__).with_name("sharded_worker.py"))], env=env,
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    out = dict(line.split() for line in r.stdout.splitlines() if line.count(" ") == 1)
    assert int(out["devices_used"]) == 4
    assert int(out["shape"]) == 6  # padding removed
    assert float(out["max_abs_diff"]) < 1e-5
