"""Lockstep speed against real time at Ts = 6 ms (target >= 10x).

Two measurements, each repeated (medians reported):

- the loop: ``rotor_sim_node`` (lockstep, owns ``/clock``, sent every 60 ms of
  sim time as ``fracpd-bringup`` does) and ``controller_node`` (lockstep, sim
  time) as separate processes, following a long trapezoid from
  ``trajectory_node``; the speed is the simulator's sample count (from its
  ``/diagnostics``) over a window of wall time, times Ts;
- the main job: ``fracpd-bringup --mode lockstep`` (the loop plus the recorder
  that records it), its own real-time factor per law (the recorder's span of
  node time over the wall time it took).

Run: ``.venv/bin/python bench/bench_lockstep.py [--repeat N] [--window S]``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.utilities import try_shutdown

from fracpd_ros import topics

SAMPLE_TIME_S = 0.006
BIN = Path(sys.executable).parent
WARMUP_S = 2.0
MIN_REPORTS = 2
"""Two sample counts make a rate."""


def _exe(name: str) -> str:
    found = shutil.which(name, path=str(BIN))
    if found is None:
        msg = f"{name} is not installed in {BIN} (make venv)"
        raise RuntimeError(msg)
    return found


def loop_speed(window_s: float) -> float:
    """Sim time / wall time of sim + controller (+ the trajectory) in lockstep."""
    argvs = [
        [_exe("rotor_sim_node"), "--ros-args", "-p", "mode:=lockstep", "-p", "clock_period:=0.06"],
        [
            _exe("controller_node"),
            "--ros-args",
            "-p",
            "mode:=lockstep",
            "-p",
            "use_sim_time:=true",
            "-p",
            "command_type:=joint_state",
        ],
        [
            _exe("trajectory_node"),
            "--ros-args",
            "-p",
            "use_sim_time:=true",
            "-p",
            "t_fin:=1000.0",
            "-p",
            "theta_r:=8000.0",
        ],
    ]
    processes = [
        subprocess.Popen(a, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # noqa: S603
        for a in argvs
    ]
    node = Node("lockstep_bench")
    samples: list[tuple[float, int]] = []

    def on_diagnostics(msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name.startswith(topics.SIMULATOR_NODE):
                values = {kv.key: kv.value for kv in status.values}
                samples.append((time.monotonic(), int(values["samples"])))

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, 10)
    try:
        deadline = time.monotonic() + 60.0
        while len(samples) < MIN_REPORTS and time.monotonic() < deadline:  # up and stepping
            rclpy.spin_once(node, timeout_sec=0.1)
        start = time.monotonic()
        while time.monotonic() - start < WARMUP_S + window_s:
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        for process in processes:
            process.send_signal(2)
        for process in processes:
            process.wait(timeout=30)
        node.destroy_node()
    window = [(t, n) for t, n in samples if t >= start + WARMUP_S]
    if len(window) < MIN_REPORTS:
        msg = "no /diagnostics from rotor_sim_node in the window"
        raise RuntimeError(msg)
    (t0, n0), (t1, n1) = window[0], window[-1]
    return (n1 - n0) * SAMPLE_TIME_S / (t1 - t0)


def bringup_speeds() -> dict[str, float]:
    """Real-time factor of each law in one ``fracpd-bringup`` lockstep run."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run.json"
        subprocess.run(  # noqa: S603
            [
                _exe("fracpd-bringup"),
                "--json",
                str(out),
                "--domain-id",
                os.environ["ROS_DOMAIN_ID"],
            ],
            check=True,
            stdout=subprocess.DEVNULL,
        )
        record = json.loads(out.read_text())
    return {law: timing["real_time_factor"] for law, timing in record["timing"].items()}


def main() -> int:
    """Measure and print the medians."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="repetitions of each measurement")
    parser.add_argument("--window", type=float, default=8.0, help="loop window, wall seconds")
    args = parser.parse_args()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.setdefault("ROS_DOMAIN_ID", "92")
    rclpy.init()
    loops: list[float] = []
    mains: list[float] = []
    try:
        for _ in range(args.repeat):
            loops.append(loop_speed(args.window))
            mains += bringup_speeds().values()
    finally:
        try_shutdown()
    print(f"lockstep at Ts = {SAMPLE_TIME_S * 1e3:g} ms, {os.cpu_count()} CPUs")
    print(
        f"  loop (sim + controller):     median {statistics.median(loops):5.1f}x real time  "
        f"(runs: {', '.join(f'{v:.1f}' for v in loops)})"
    )
    print(
        f"  fracpd-bringup (+ recording): median {statistics.median(mains):5.1f}x real time  "
        f"(law runs: {', '.join(f'{v:.1f}' for v in mains)})"
    )
    print("  target: >= 10x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
