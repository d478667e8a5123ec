"""Highest controller rate sustained in real time with < 1 % missed deadlines.

Runs ``fracpd-bringup``'s real-time loop (rotor_sim_node and controller_node in
separate processes, the simulator publishing joint states at 1 kHz) with
PDD^{1/2} at shrinking sample times and prints the share of missed deadlines;
a run the bag analysis refuses (the watchdog held the joint) is a row too.
Run: ``.venv/bin/python bench/bench_rate.py``.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from fracpd_ros.bringup import BringupError, RunSpec, StopFlag, child_environment, run_law
from fracpd_ros.core import Law, TrapezoidalProfile
from fracpd_ros.loop.parameters import Mode

SAMPLE_TIMES_S = (0.006, 0.004, 0.002, 0.001)
TARGET_MISSED = 0.01


def main() -> None:
    """Print one line per sample time and the fastest that meets the target."""
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env = child_environment(200 + os.getpid() % 30, "LOCALHOST")
    stop = StopFlag()
    stop.install()
    best = None
    print(f"{'Ts [ms]':>8} {'rate [Hz]':>10} {'samples':>8} {'missed':>7} {'missed %':>9}")
    with tempfile.TemporaryDirectory(prefix="fracpd-rate-") as scratch:
        work = Path(scratch)
        for ts in SAMPLE_TIMES_S:
            spec = RunSpec(
                Law.PDD_HALF,
                Mode.REALTIME,
                TrapezoidalProfile(),
                timeout_s=60.0,
                overrides={"sample_time": ts},
            )
            name = f"{ts * 1e3:g}ms"
            try:
                run = run_law(
                    spec, env=env, log_dir=work / name, bag=work / name / "bag", stop=stop
                )
            except BringupError as exc:
                print(f"{ts * 1e3:>8.1f} {1 / ts:>10.0f}  refused: {str(exc).splitlines()[0]}")
                continue
            samples, missed = run.analysis.time_s.size, run.analysis.missed_deadlines
            share = missed / max(samples, 1)
            print(f"{ts * 1e3:>8.1f} {1 / ts:>10.0f} {samples:>8} {missed:>7} {100 * share:>8.2f}%")
            if share < TARGET_MISSED:
                best = ts
    rate = "none" if best is None else f"{1 / best:.0f} Hz"
    print(f"highest rate with < 1 % missed deadlines: {rate} (target 1 kHz)")


if __name__ == "__main__":
    main()
