"""motion_vs_gating bars: per volunteer, the INR with exhale gating, all frames uncompensated,
and all frames with the motion model, learned and (where run) with the true w (issue 10).

    python -m experiments.figures.motion multirun/motion_vs_gating/<date>/<time> --out results/figures/motion_vs_gating.png
"""

from __future__ import annotations

import numpy as np

from experiments.figures.bars import value
from experiments.figures.common import legend_below, plt, runs_and_out, save
from experiments.motion_tables import COMPENSATION, COMPENSATION_NAMES, by_volunteer

COLOURS = {"exhale": "tab:blue", "none": "tab:gray", "motion": "tab:red", "motion_oracle": "tab:orange"}
PANELS = (("assd_mm", "ASSD (mm)"), ("hd95_mm", "HD95 (mm)"), ("dice", "Dice"),
          ("laplacian_mean_mm", "roughness mean (mm)"), ("abs_diameter_error_mm", "|diameter error| (mm)"),
          ("abs_volume_change", "|volume change|"))


def cell(method: dict, key: str) -> float:
    if key == "abs_volume_change":
        v = method.get("volume_change")
        return abs(v) if isinstance(v, (int, float)) else np.nan
    return value(method, key)[0]


def main(argv=None) -> None:
    runs, out = runs_and_out(argv, __doc__, "results/figures/motion_vs_gating.png")
    vols = by_volunteer(runs)
    x = np.arange(len(vols))
    modes_present = [m for m in COMPENSATION if any(m in v for v in vols.values())]
    width = 0.8 / len(modes_present)
    fig, axes = plt.subplots(2, 3, figsize=(13, 7), constrained_layout=True)
    for ax, (key, title) in zip(axes.ravel(), PANELS):
        for k, mode in enumerate(modes_present):
            vals = [cell(modes[mode].method("inr"), key) if mode in modes else np.nan for modes in vols.values()]
            ax.bar(x + (k - (len(modes_present) - 1) / 2) * width, vals, width, color=COLOURS[mode],
                   label=COMPENSATION_NAMES[mode])
        ax.set_title(title, fontsize=9)
        ax.set_xticks(x, [v.upper() for v in vols], fontsize=8)
    legend_below(fig, axes[0, 0])
    fig.suptitle("Free breathing, INR: exhale gating vs every frame (uncompensated / motion model / "
                 "motion model with the true w)", fontsize=10)
    print(save(fig, out))


if __name__ == "__main__":
    main()
