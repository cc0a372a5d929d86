"""Roughness and accuracy bars of Table I: compounding vs INR per cell.

    python -m experiments.figures.bars multirun/table1/<date>/<time> --out results/figures/bars.png
"""

from __future__ import annotations


import numpy as np

from experiments.figures.common import legend_below, METHOD_COLOURS, cell_label, plt, runs_and_out, save
from experiments.results import table1_order

PANELS = (("laplacian_mean_mm", "roughness mean (mm)"), ("laplacian_median_mm", "roughness median (mm)"),
          ("assd_mm", "ASSD (mm)"), ("hd95_mm", "HD95 (mm)"), ("dice", "Dice"),
          ("abs_diameter_error_mm", "|diameter error| (mm)"))


def value(method: dict, key: str) -> tuple[float, float]:
    if key == "abs_diameter_error_mm":
        v = method.get("diameter_error_mm")
        return (abs(v), method.get("diameter_error_mm_std", 0.0)) if isinstance(v, (int, float)) else (np.nan, 0.0)
    v = method.get(key)
    return (float(v), float(method.get(f"{key}_std", 0.0))) if isinstance(v, (int, float)) else (np.nan, 0.0)


def main(argv=None) -> None:
    runs, out = runs_and_out(argv, __doc__, "results/figures/bars.png")
    runs = table1_order(runs)
    x = np.arange(len(runs))
    fig, axes = plt.subplots(2, 3, figsize=(13, 7), constrained_layout=True)
    for ax, (key, title) in zip(axes.ravel(), PANELS):
        for k, m in enumerate(("compounding", "inr")):
            vals = np.array([value(r.method(m), key) for r in runs])
            ax.bar(x + (k - 0.5) * 0.38, vals[:, 0], 0.38, yerr=vals[:, 1], color=METHOD_COLOURS[m],
                   label="no INR (compounding)" if m == "compounding" else "with INR")
        ax.set_title(title, fontsize=9)
        ax.set_xticks(x, [cell_label(r) for r in runs], rotation=20, fontsize=7)
    legend_below(fig, axes[0, 0])
    print(save(fig, out))


if __name__ == "__main__":
    main()
