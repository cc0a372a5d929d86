"""Paper Fig. 5: the probe's AP trajectory in both scan modes with the training frames marked.

    python -m experiments.figures.trajectory multirun/table1/<date>/<time> --out results/figures/trajectory.png

Reads each run's ``selection.npz`` (timestamps, probe trajectory in W mm, training mask).
"""

from __future__ import annotations


import numpy as np

from experiments.figures.common import cell_label, plt, runs_and_out, save
from experiments.results import table1_order


def main(argv=None) -> None:
    runs, out = runs_and_out(argv, __doc__, "results/figures/trajectory.png")
    runs = table1_order([r for r in runs if (r.path / "selection.npz").exists()])
    if not runs:
        raise SystemExit("no run with selection.npz (and a probe trajectory) under the given paths")
    fig, axes = plt.subplots(len(runs), 1, figsize=(10, 2.4 * len(runs)), squeeze=False, constrained_layout=True)
    for ax, r in zip(axes[:, 0], runs):
        with np.load(r.path / "selection.npz") as z:
            t, kept = z["timestamps"], z["train_mask"].astype(bool)
            if "trajectory" not in z.files:
                raise SystemExit(f"{r.path}: selection.npz holds no probe trajectory")
            h = z["trajectory"][:, 2]
        ax.plot(t, h, ".-", lw=0.8, ms=2, color="0.35", label="probe tip AP height (kept frames)")
        ax.plot(t[kept], h[kept], "o", ms=3, color="tab:red", label=f"training frames ({kept.sum()})")
        ax.set_title(f"{cell_label(r)} ({r.filter} filter)", fontsize=9, loc="left")
        ax.set_ylabel("AP (mm)")
        ax.legend(loc="best", fontsize=7)
    axes[-1, 0].set_xlabel("time (s)")
    print(save(fig, out))


if __name__ == "__main__":
    main()
