"""How much of the crowd's distance RMSE is the scene's: the hindsight bound of a follower on
her line (:mod:`follower.evaluation.line_bound`) beside the follower's own RMSE.

For each crowd variant the bound is computed at several clearances (the benchmark's
intrusion distance, 0.45 m from the footprint to a passer-by's centre, plus a margin), with
and without the robot always able to stop short of her should she stop at 3 m/s^2 (the
follow law's braking cap in company; a bound with it is one for a follower that also keeps
person_stops' distance, without it one that knows she will not stop), and,
with ``--sweep DIR`` (a ``follower sweep`` of the crowd), the sweep's RMSE of the same
variant beside it: the median of both over the variants, and the median of the paired gap.
A gap near 0 at the margin the safety layer keeps says the follower is as good as a
clairvoyant one on her line; the RMSE target is then the scene's, not the follower's.

Run: .venv/bin/python benchmarks/bench_line_bound.py [--variants N] [--sweep DIR]
"""

import argparse
import csv
import math
import time
from pathlib import Path

import numpy as np

from follower.evaluation.line_bound import LineBoundParams, line_bound
from follower.scene import _footprint_radius_m, load_scene
from follower.variation import draw_variant

SCENE = Path(__file__).resolve().parent.parent / "scenes" / "crowd.yaml"
CASES = ((0.0, 0.0, 0.0), (0.1, 0.0, 0.0), (0.2, 0.0, 0.0), (0.0, 3.0, 0.0), (0.1, 3.0, 0.0),
         (0.1, 3.0, 0.24))
"""(margin [m], her hardest stop [m/s^2], 0: the robot need not be able to stop short; how
late the robot sees her stop [s], 0.24: the follow law's ``reaction_time_s``)."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", type=int, default=4)
    parser.add_argument("--sweep", type=Path, default=None,
                        help="a follower sweep folder of the crowd (its runs.csv)")
    args = parser.parse_args()
    actual = {}
    if args.sweep is not None:
        with open(args.sweep / "runs.csv") as f:
            actual = {int(r["variant_seed"]): float(r["rmse_distance_m"])
                      for r in csv.DictReader(f) if r["scene"] == "crowd"}
    scene = load_scene(SCENE)
    footprint = _footprint_radius_m()
    start = time.perf_counter()
    bounds = {case: [] for case in CASES}
    for seed in range(args.variants):
        variant = draw_variant(scene, seed)
        for margin, stop, late in CASES:
            params = LineBoundParams(clearance_m=0.45 + margin, target_stop_decel_mps2=stop,
                                     target_reaction_s=late)
            bounds[margin, stop, late].append(line_bound(variant, footprint, params).rmse_m)
    seconds = (time.perf_counter() - start) / (args.variants * len(CASES))
    print(f"crowd, variants 0-{args.variants - 1}: the hindsight RMSE bound of a follower on "
          f"her line ({seconds:.1f} s a bound)")
    print("  margin [m]  her stop [m/s^2]  seen late [s]  median bound [m]  p95 bound [m]" + (
        "  median sweep [m]  median gap [m]" if actual else ""))
    for margin, stop, late in CASES:
        b = np.array(bounds[margin, stop, late])
        row = f"  {margin:10.2f}  {stop if stop else 'none':>16}  {late:13.2f}" \
            f"  {np.median(b):16.3f}" \
            f"  {np.percentile(b, 95):13.3f}"
        paired = [(actual[s], b[s]) for s in range(args.variants) if s in actual]
        if paired:
            a, c = np.array(paired).T
            finite = np.isfinite(c)
            gap = np.median(a[finite] - c[finite]) if np.any(finite) else math.nan
            row += f"  {np.median(a):16.3f}  {gap:14.3f}"
        print(row)


if __name__ == "__main__":
    main()
