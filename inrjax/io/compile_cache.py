"""JAX's persistent compilation cache, kept beside the simulated-sweep cache.

A Hydra multirun, an ablation grid launched as separate processes, or the next run of the
same experiment compiles the same programs again (on 2 CPU cores the simulator's frame step
alone takes ~14 s to compile). With the cache, XLA loads them from disk instead.
"""

from __future__ import annotations

import os
from pathlib import Path

ENV = "JAX_COMPILATION_CACHE_DIR"


def enable_compilation_cache(cache_dir: str | os.PathLike | None) -> str | None:
    """Point JAX's compilation cache at ``cache_dir/jax``; returns the directory in use.

    An explicit ``JAX_COMPILATION_CACHE_DIR`` (or a cache already configured in this process)
    wins; ``cache_dir=None`` with neither leaves caching off and returns ``None``. Call before
    the first compilation: JAX opens its cache once per process.
    """
    import jax

    current = os.environ.get(ENV) or jax.config.jax_compilation_cache_dir
    if current:
        return str(current)
    if cache_dir is None:
        return None
    path = (Path(cache_dir) / "jax").resolve()
    path.mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(path))
    return str(path)
