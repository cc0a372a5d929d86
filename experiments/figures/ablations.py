"""Ablation curves: INR metrics (seed mean ± std) against the swept value of an ablation multirun.

    python -m experiments.figures.ablations multirun/ablate_encoding/<date>/<time> --out results/figures/ablate_encoding.png

With two swept keys (e.g. depth x width) the first is the x axis and the second gives one line each.
"""

from __future__ import annotations


import numpy as np

from experiments.figures.bars import value
from experiments.figures.common import plt, runs_and_out, save
from experiments.tables import swept_keys

PANELS = (("assd_mm", "ASSD (mm)"), ("laplacian_mean_mm", "roughness mean (mm)"), ("dice", "Dice"),
          ("abs_diameter_error_mm", "|diameter error| (mm)"))


def as_number(v: str | None):
    try:
        return float(v)
    except (TypeError, ValueError):
        return v


def main(argv=None) -> None:
    runs, out = runs_and_out(argv, __doc__, None)
    keys = swept_keys(runs)
    if not keys:
        raise SystemExit("these runs vary no override: not an ablation multirun")
    xkey, lkey = keys[0], (keys[1] if len(keys) > 1 else None)
    groups: dict = {}
    for r in runs:
        groups.setdefault(r.override(lkey) if lkey else "", []).append(r)
    fig, axes = plt.subplots(1, len(PANELS), figsize=(4 * len(PANELS), 3.4), constrained_layout=True)
    for ax, (key, title) in zip(axes, PANELS):
        for label, rs in groups.items():
            xs = [as_number(r.override(xkey)) for r in rs]
            numeric = all(isinstance(x, float) for x in xs)
            order = np.argsort(xs) if numeric else np.arange(len(xs))
            vals = np.array([value(rs[i].method("inr"), key) for i in order])
            pos = np.array(xs, dtype=float)[order] if numeric else np.arange(len(xs))
            ax.errorbar(pos, vals[:, 0], yerr=vals[:, 1], marker="o", capsize=3,
                        label=f"{lkey}={label}" if lkey else "INR")
            if not numeric:
                ax.set_xticks(pos, [str(xs[i]) for i in order])
        comp = [value(r.method("compounding"), key)[0] for r in runs if r.method("compounding")]
        if comp:
            ax.axhline(np.nanmean(comp), color="tab:gray", ls="--", lw=1, label="compounding")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(xkey, fontsize=8)
    axes[0].legend(fontsize=7)
    print(save(fig, out))


if __name__ == "__main__":
    main()
