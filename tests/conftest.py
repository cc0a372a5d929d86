"""Shared fixtures. Tests run on the CPU (JAX_PLATFORMS=cpu in `make test`)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("JAX_PLATFORMS", "cpu")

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
