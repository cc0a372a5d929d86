"""Run outputs: ``metrics.json``, resolved config, ``env.json`` (all atomic)."""

from __future__ import annotations

import json
import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from inrjax.io.atomic import write_text

PACKAGES = ("jax", "jaxlib", "flax", "optax", "orbax-checkpoint", "hydra-core", "numpy", "scipy",
            "mujoco", "mujoco-mjx", "trimesh", "scikit-image", "SimpleITK", "pymeshlab")


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x


def write_json(path: str | os.PathLike, obj: Any) -> Path:
    write_text(path, json.dumps(_jsonable(obj), indent=2, sort_keys=True) + "\n")
    return Path(path)


def git_sha() -> str | None:
    """The code's commit: ``$INRJAX_GIT_SHA`` if set, else the checkout's ``HEAD``.

    The variable is for copies whose ``.git`` is not the code's own (the device tool's checkout
    keeps the session's first commit while the working tree is today's: pass the local
    ``git rev-parse HEAD`` to a run there)."""
    if os.environ.get("INRJAX_GIT_SHA"):
        return os.environ["INRJAX_GIT_SHA"]
    try:
        root = Path(__file__).resolve().parents[2]
        return subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                              text=True, timeout=5, check=True).stdout.strip()
    except Exception:
        return None


def environment() -> dict[str, Any]:
    """Git sha, package versions, Python and the JAX devices."""
    import jax

    versions = {}
    for p in PACKAGES:
        try:
            versions[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            versions[p] = None
    return {
        "git_sha": git_sha(), "python": platform.python_version(), "platform": platform.platform(),
        "packages": versions, "devices": [str(d) for d in jax.devices()], "backend": jax.default_backend(),
        "device_kind": jax.devices()[0].device_kind, "cpu_count": os.cpu_count(),
    }
