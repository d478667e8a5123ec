"""Speed and accuracy of the step-index maps (issue: both maps in <= 120 s on 2 cores).

Measured side by side in one run:

1. the core's exact ``step_metrics``, one gain set at a time, on random points
   of the paper's grids (the median time per set, projected to both maps);
2. the batched evaluator in one process on the same points;
3. both full maps (PD^μ 201×161, PDD^{1/2} 201×161 = 64,722 sets) through
   ``compute_map`` with the given workers;

and the largest deviation of the batched values from the exact ones at those
points (times in steps of the 0.01 grid, overshoot and energy relative).

Run: ``.venv/bin/python bench/bench_maps.py [--workers N] [--points N] [--quick]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from fracpd_ros.core import Law, Tuning, step_metrics
from fracpd_ros.core.metrics import STEP_GRID_AD
from fracpd_ros.tuning import MapGrid, compute_map, evaluate
from fracpd_ros.tuning.evaluation import default_workers
from fracpd_ros.tuning.maps import INDEXES

TARGET_S = 120.0


def random_points(count: int, rng: np.random.Generator) -> list[Tuning]:
    """``count`` points drawn from the paper's two grids, half each."""
    tunings = []
    for law in (Law.PD_MU, Law.PDD_HALF):
        grid = MapGrid.regular(law)
        first = rng.choice(grid.first, count // 2)
        second = rng.choice(grid.second, count // 2)
        tunings += [grid.tuning(float(a), float(b)) for a, b in zip(first, second, strict=True)]
    return tunings


def deviation(name: str, ours: float, exact: float) -> float:
    """Time indexes in grid steps, the others relative; 0 where both are undefined."""
    if np.isnan(ours) and np.isnan(exact):
        return 0.0
    if np.isnan(ours) != np.isnan(exact):
        return float("inf")
    if name in ("settling_time", "rise_time"):
        return abs(ours - exact) / STEP_GRID_AD
    return abs(ours - exact) / max(abs(exact), 1e-12)


def main() -> None:
    """Run the benchmark and print its table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=default_workers())
    parser.add_argument("--points", type=int, default=200, help="random points to compare")
    parser.add_argument("--quick", action="store_true", help="maps at 10x coarser steps")
    args = parser.parse_args()
    print(f"cpus available: {default_workers()} (os.cpu_count {os.cpu_count()})")

    tunings = random_points(args.points, np.random.default_rng(5))
    single_s = []
    exact = []
    for tuning in tunings:
        started = time.perf_counter()
        exact.append(step_metrics(tuning))
        single_s.append(time.perf_counter() - started)
    batched_s = []
    for _ in range(3):
        started = time.perf_counter()
        fast = evaluate(tunings, workers=1)
        batched_s.append((time.perf_counter() - started) / len(tunings))
    worst = {
        name: max(
            deviation(name, getattr(fast[i], name), getattr(m, name)) for i, m in enumerate(exact)
        )
        for name in INDEXES
    }
    flags = sum(
        (fast.stable[i], fast.settled[i]) != (m.stable, m.settled) for i, m in enumerate(exact)
    )
    per_set = statistics.median(single_s)
    per_set_batched = statistics.median(batched_s)
    print(f"\naccuracy at {len(tunings)} random paper-grid points (batched vs exact step_metrics):")
    print(f"  settling time {worst['settling_time']:.2e} steps of the 0.01 grid")
    print(f"  rise time     {worst['rise_time']:.2e} steps of the 0.01 grid")
    print(f"  overshoot     {worst['overshoot_pct']:.2e} relative")
    print(f"  energy        {worst['settling_energy']:.2e} relative")
    print(f"  stable/settled flags differing: {flags}")
    print("\nper gain set, one process (median):")
    print(
        f"  core step_metrics, one at a time: {1e3 * per_set:7.2f} ms = {1 / per_set:6.1f} sims/s"
    )
    print(
        f"  batched evaluator:                {1e3 * per_set_batched:7.2f} ms "
        f"= {1 / per_set_batched:6.1f} sims/s  ({per_set / per_set_batched:.0f}x)"
    )

    scale = 10 if args.quick else 1
    total_s = 0.0
    count = 0
    print(f"\nfull maps, {args.workers} workers{' (quick: 10x coarser)' if args.quick else ''}:")
    for law in (Law.PD_MU, Law.PDD_HALF):
        grid = MapGrid.regular(law, 0.01 * scale, 0.05 * scale)
        step_map = compute_map(grid, workers=args.workers)
        total_s += step_map.elapsed_s
        count += step_map.stable.size
        print(
            f"  {law.value:<9} {step_map.stable.size:6d} sims {step_map.elapsed_s:7.1f} s "
            f"{step_map.simulations_per_s:7.0f} sims/s"
        )
    serial_s = count * per_set
    verdict = "met" if total_s <= TARGET_S else "MISSED"
    target = "" if args.quick else f"(target <= {TARGET_S:.0f} s: {verdict})"
    print(f"  both      {count:6d} sims {total_s:7.1f} s {count / total_s:7.0f} sims/s  {target}")
    print(
        f"  speed-up against the core one set at a time: {serial_s / total_s:.0f}x "
        f"({serial_s:.0f} s projected from the median)"
    )


if __name__ == "__main__":
    main()
