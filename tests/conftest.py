"""Shared fixtures. Tests run on the CPU (JAX_PLATFORMS=cpu in `make test`)."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("JAX_PLATFORMS", "cpu")


def pytest_configure(config):
    """One JAX compilation cache for the whole session: the xdist workers and the subprocess
    runs inherit it, so a program compiled once (the simulator's frame step, ~14 s here) is
    loaded from disk by every later test, worker and multirun job. Fresh per session, so a
    test run never depends on an earlier one."""
    if "PYTEST_XDIST_WORKER" not in os.environ and "JAX_COMPILATION_CACHE_DIR" not in os.environ:
        config._inrjax_jax_cache = tempfile.mkdtemp(prefix="inrjax-test-jaxcache-")
        os.environ["JAX_COMPILATION_CACHE_DIR"] = config._inrjax_jax_cache


def pytest_unconfigure(config):
    path = getattr(config, "_inrjax_jax_cache", None)
    if path:
        shutil.rmtree(path, ignore_errors=True)

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    if not SHARED_DATA.exists():
        pytest.skip(f"reference data not found at {SHARED_DATA}")
    return SHARED_DATA


@pytest.fixture
def tiny_sweep():
    """A 12-frame 24 x 24 tube sweep (fresh copy per test)."""
    from inrjax.data.synthetic import default_geometry, tube_sweep

    sweep, _ = tube_sweep(num_frames=12, length_mm=36.0, geometry=default_geometry(24, 24))
    return sweep


@pytest.fixture
def rng():
    return np.random.default_rng(0)
