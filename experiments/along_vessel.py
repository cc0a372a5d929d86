"""How well the breathing shift of the anatomy (along the sweep axis and along AP) is estimated
from the images, on simulated free-breathing sweeps whose true motion is known (issue 10).

    python -m experiments.along_vessel --volunteers v1,v2,r1,r2,r3 --seeds 4,5,6,7,8,9,10,11,12,13,14,15,16,17,18,19

``--seeds`` are ``volunteer=random`` seeds: the image-based estimator was designed on V1, V2,
R1-R3 and seeds 4-11; seeds 12-19 were held out until it was fixed. Each sweep is simulated (or
read from ``cache_dir``) as ``motion_vs_gating`` does; prints, per sweep, the estimates ``c``
(along the sweep axis) and ``ap`` (along AP) against the truth, the gain over ``c = 0`` and
whether the pipeline would use it.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np


def sweeps(volunteers: list[str], seeds: list[int]):
    """``(name, sweep, truth)`` of each volunteer preset and random seed, free breathing."""
    from inrjax.app.config import compose_typed
    from inrjax.app.run import load_sweep

    runs = [(v, [f"volunteer={v}"]) for v in volunteers] + [
        (f"seed {s}", ["volunteer=random", f"volunteer.seed={s}"]) for s in seeds]
    for name, ov in runs:
        sweep, truth = load_sweep(compose_typed(["experiment=motion_vs_gating", "breathing=motion", *ov]))
        yield name, sweep, truth


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--volunteers", default="v1,v2,r1,r2,r3")
    ap.add_argument("--seeds", default="4,5,6,7,8,9,10,11,12,13,14,15,16,17,18,19")
    a = ap.parse_args(argv)
    from inrjax.breathing.along_vessel import estimate_along_vessel
    from inrjax.breathing.state import breathing_state_mm

    vols = [v for v in a.volunteers.split(",") if v]
    seeds = [int(s) for s in a.seeds.split(",") if s]
    print(f"{'sweep':>8} {'c est':>6} {'c true':>6} {'ap est':>6} {'ap true':>7} {'gain':>6}  used")
    for name, sweep, truth in sweeps(vols, seeds):
        s, _ = breathing_state_mm(sweep.trajectory, sweep.timestamps)
        est = estimate_along_vessel(sweep.frames, sweep.labels, sweep.W_T_I, s, sweep.valid)
        true_c = float(np.asarray(truth.motion_w) @ est.axis)
        true_ap = float(np.asarray(truth.motion_w) @ est.ap_direction)
        print(f"{name:>8} {est.c:+6.2f} {true_c:+6.2f} {est.ap:6.2f} {true_ap:7.2f} {est.gain:6.3f}  "
              f"{'yes' if est.informative else 'no'}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
