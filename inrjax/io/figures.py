"""Run figures (PNG, offscreen): the breathing trajectory with the kept frames (paper Fig. 5)
and a cross-section of the reconstructions against the truth. Written atomically."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from inrjax.io.atomic import atomic_path  # noqa: E402


def _save(fig, path: Path) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, bbox_inches="tight", format="png")
    plt.close(fig)
    return path


def trajectory_figure(path: Path, t_s: np.ndarray, height_mm: np.ndarray, kept: np.ndarray,
                      force_n: np.ndarray | None = None) -> Path:
    """Probe-tip AP height over time (mm), training frames marked; contact force below."""
    rows = 2 if force_n is not None else 1
    fig, axes = plt.subplots(rows, 1, figsize=(9, 2.6 * rows), sharex=True, squeeze=False)
    ax = axes[0, 0]
    ax.plot(t_s, height_mm, lw=1, color="0.3", label="probe tip AP height")
    ax.plot(t_s[kept], height_mm[kept], ".", ms=4, color="tab:red", label="training frames")
    ax.set_ylabel("AP height (mm)")
    ax.legend(loc="upper right", fontsize=8)
    if force_n is not None:
        axes[1, 0].plot(t_s, force_n, lw=1, color="tab:blue")
        axes[1, 0].axhspan(4.0, 6.0, color="tab:blue", alpha=0.1)
        axes[1, 0].set_ylabel("contact force (N)")
    axes[-1, 0].set_xlabel("time (s)")
    return _save(fig, path)


def section_figure(path: Path, volumes: dict[str, np.ndarray], spacing_mm, axis: int = 1,
                   level: float = 0.5) -> Path:
    """The ``level`` contour of each label volume ``[X, Y, Z]`` in the middle slice across ``axis``."""
    names = list(volumes)
    mid = next(iter(volumes.values())).shape[axis] // 2
    fig, ax = plt.subplots(figsize=(6, 5))
    colours = ["k", "tab:red", "tab:blue", "tab:green"]
    other = [a for a in range(3) if a != axis]
    for name, c in zip(names, colours):
        sl = np.take(volumes[name], mid, axis=axis)
        xs = np.arange(sl.shape[0]) * spacing_mm[other[0]]
        zs = np.arange(sl.shape[1]) * spacing_mm[other[1]]
        if sl.min() < level < sl.max():
            ax.contour(xs, zs, sl.T, levels=[level], colors=c)
        ax.plot([], [], color=c, label=name)
    ax.set_aspect("equal")
    ax.set_xlabel("mm")
    ax.set_ylabel("mm")
    ax.set_title(f"section {mid} across axis {axis}")
    ax.legend(fontsize=8)
    return _save(fig, path)
