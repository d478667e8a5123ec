"""``fracpd-analyze`` on a 60 s, 1 kHz bag (target <= 5 s).

Writes a bag as recorder_node would for a 60 s run with Ts = 1 ms: the
controller state, joint states, effort commands and /clock at 1 kHz each
(240,000 messages) plus the trajectory, from the core's discrete-time
simulation of PDD^{1/2} on a 58 s trapezoid. Then times ``fracpd-analyze BAG``
as a fresh process (Python start-up included) and ``analyze_bag`` in-process;
medians of ``REPEATS`` runs. Also checks the metrics against the core's own.

Run: ``.venv/bin/python bench/bench_analyze.py``
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from fracpd_ros import topics
from fracpd_ros.bag import BagWriter, jazzy_typestore
from fracpd_ros.bag.analysis import analyze_bag
from fracpd_ros.bag.custom_data import PARAMETERS_KEY
from fracpd_ros.bag.messages import controller_state_cdr, trajectory_cdr
from fracpd_ros.core import (
    PAPER_FRICTION_KF,
    ControllerConfig,
    TrapezoidalProfile,
    simulate_discrete,
    tracking_metrics,
)
from fracpd_ros.loop.controller_state import simulation_row
from fracpd_ros.loop.trajectory import profile_trajectory
from fracpd_ros.paper.tables import trajectory_gains

SAMPLE_TIME_S = 0.001
T_FIN_S = 58.0
SETTLE_S = 2.0
REPEATS = 5
ARRAY = "std_msgs/msg/Float64MultiArray"
CLOCK = "rosgraph_msgs/msg/Clock"
JOINT_STATE = "sensor_msgs/msg/JointState"
TRAJECTORY = "trajectory_msgs/msg/JointTrajectory"


def _cdr(msgtype: str, message: Any) -> bytes:  # noqa: ANN401 - rosbags messages are dynamic
    return bytes(jazzy_typestore().serialize_cdr(message, msgtype))


def write_bag(path: Path) -> tuple[int, dict[str, float]]:
    """Write the 60 s bag; its message count and the core's metrics of the same run."""
    types = jazzy_typestore().types
    profile = TrapezoidalProfile(alpha=0.2, duration_s=T_FIN_S, displacement_rad=800.0)
    config = ControllerConfig(
        trajectory_gains()["pdd_half"], sample_time_s=SAMPLE_TIME_S, friction_kf=PAPER_FRICTION_KF
    )
    result = simulate_discrete(config, profile, T_FIN_S + SETTLE_S)
    empty = types["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
    time_msg, header = types["builtin_interfaces/msg/Time"], types["std_msgs/msg/Header"]
    with BagWriter(path) as writer:
        bag_topics = {
            topics.TRAJECTORY_TOPIC: TRAJECTORY,
            topics.CONTROLLER_STATE_TOPIC: ARRAY,
            topics.JOINT_STATES_TOPIC: JOINT_STATE,
            topics.ARRAY_COMMAND_TOPIC: ARRAY,
            topics.CLOCK_TOPIC: CLOCK,
        }
        for topic, msgtype in bag_topics.items():
            writer.add_topic(topic, msgtype)
        trajectory = trajectory_cdr(profile_trajectory(profile, ("axis",)))
        writer.write(topics.TRAJECTORY_TOPIC, 0, trajectory)
        for k, t in enumerate(result.time_s):
            ns = round(float(t) * 1e9)
            stamp = time_msg(*divmod(ns, 1_000_000_000))
            joints = types[JOINT_STATE](
                header=header(stamp=stamp, frame_id=""),
                name=["axis"],
                position=np.array([result.position[k]]),
                velocity=np.array([result.velocity[k]]),
                effort=np.array([result.command[k]]),
            )
            command = types[ARRAY](layout=empty, data=np.array([result.command[k]]))
            writer.write(topics.CLOCK_TOPIC, ns, _cdr(CLOCK, types[CLOCK](stamp)))
            writer.write(topics.JOINT_STATES_TOPIC, ns + 1, _cdr(JOINT_STATE, joints))
            writer.write(topics.ARRAY_COMMAND_TOPIC, ns + 2, _cdr(ARRAY, command))
            state = controller_state_cdr(("axis",), simulation_row(result, k, sample=k))
            writer.write(topics.CONTROLLER_STATE_TOPIC, ns + 3, state)
        controller = {topics.node_path(topics.CONTROLLER_NODE): {"law": "pdd_half"}}
        writer.set_custom_data(PARAMETERS_KEY, json.dumps(controller))
        count = writer.message_count
    return count, tracking_metrics(result).as_dict()


def main() -> None:
    """Write the bag, time the analysis, print medians and the metric check."""
    with tempfile.TemporaryDirectory() as scratch:
        bag = Path(scratch) / "run_60s"
        started = time.perf_counter()
        count, expected = write_bag(bag)
        size_mb = sum(f.stat().st_size for f in bag.iterdir()) / 1e6
        written_s = time.perf_counter() - started
        print(f"bag: {count} messages, {size_mb:.1f} MB, written in {written_s:.1f} s")
        cli = [sys.executable, "-m", "fracpd_ros.bag.analyze_cli", str(bag), "--settle", "2"]
        process_s = []
        for _ in range(REPEATS):
            started = time.perf_counter()
            subprocess.run(cli, check=True, capture_output=True)  # noqa: S603 - our own CLI
            process_s.append(time.perf_counter() - started)
        inside_s = []
        for _ in range(REPEATS):
            started = time.perf_counter()
            run = analyze_bag(bag, settle_s=SETTLE_S)
            inside_s.append(time.perf_counter() - started)
    got = run.metrics.as_dict()
    worst = max(abs(got[k] / expected[k] - 1.0) for k in expected)
    print(f"fracpd-analyze (process): median {statistics.median(process_s):.2f} s (target <= 5 s)")
    print(f"analyze_bag (in-process): median {statistics.median(inside_s):.2f} s")
    samples = run.time_s.size
    print(f"metrics vs the core's: largest relative deviation {worst:.1e} ({samples} samples)")


if __name__ == "__main__":
    main()
