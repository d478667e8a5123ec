"""Highest controller rate sustained in real time with < 1 % missed deadlines.

Runs ``fracpd-bringup``'s real-time loop (rotor_sim_node and controller_node in
separate processes, the simulator publishing joint states at 1 kHz) with
PDD^{1/2} at shrinking sample times and prints the share of missed deadlines.
Run: ``.venv/bin/python bench/bench_rate.py``.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from fracpd_ros.bringup import child_environment, run_law
from fracpd_ros.core import TrapezoidalProfile
from fracpd_ros.core.parameters import Mode

SAMPLE_TIMES_S = (0.006, 0.004, 0.002, 0.001)
TARGET_MISSED = 0.01


def main() -> None:
    """Print one line per sample time and the fastest that meets the target."""
    env = child_environment(200 + os.getpid() % 30, "LOCALHOST")
    work = Path(tempfile.mkdtemp(prefix="fracpd-rate-"))
    best = None
    print(f"{'Ts [ms]':>8} {'rate [Hz]':>10} {'samples':>8} {'missed':>7} {'missed %':>9}")
    try:
        for ts in SAMPLE_TIMES_S:
            run = run_law(
                "pdd_half",
                mode=Mode.REALTIME,
                profile=TrapezoidalProfile(),
                duration_s=1.5,
                env=env,
                work=work / f"{ts:g}",
                timeout_s=60.0,
                overrides={"sample_time": ts},
            )
            share = run.missed_deadlines / max(run.samples, 1)
            print(
                f"{ts * 1e3:>8.1f} {1 / ts:>10.0f} {run.samples:>8} "
                f"{run.missed_deadlines:>7} {100 * share:>8.2f}%"
            )
            if share < TARGET_MISSED:
                best = ts
    finally:
        shutil.rmtree(work, ignore_errors=True)
    rate = "none" if best is None else f"{1 / best:.0f} Hz"
    print(f"highest rate with < 1 % missed deadlines: {rate} (target 1 kHz)")


if __name__ == "__main__":
    main()
