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

from fracpd_ros.bag import BagWriter, jazzy_typestore
from fracpd_ros.bag.analysis import analyze_bag
from fracpd_ros.core import (
    PAPER_FRICTION_KF,
    ControllerConfig,
    TrapezoidalProfile,
    simulate_discrete,
    tracking_metrics,
)
from fracpd_ros.core.trajectory import profile_trajectory
from fracpd_ros.paper.tables import trajectory_gains

SAMPLE_TIME_S = 0.001
T_FIN_S = 58.0
SETTLE_S = 2.0
REPEATS = 5
ARRAY = "std_msgs/msg/Float64MultiArray"
CLOCK = "rosgraph_msgs/msg/Clock"
JOINT_STATE = "sensor_msgs/msg/JointState"
TRAJECTORY = "trajectory_msgs/msg/JointTrajectory"
FIELDS = (
    *("stamp", "trajectory_time", "position_ref", "velocity_ref", "position", "velocity"),
    *("error", "proportional", "derivative", "fractional", "effort", "saturated"),
)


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
    dim = types["std_msgs/msg/MultiArrayDimension"]
    layout = types["std_msgs/msg/MultiArrayLayout"](
        dim=[dim(label="axis", size=1, stride=len(FIELDS)), dim(",".join(FIELDS), len(FIELDS), 1)],
        data_offset=0,
    )
    empty = types["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
    time_msg, header = types["builtin_interfaces/msg/Time"], types["std_msgs/msg/Header"]
    points = [
        types["trajectory_msgs/msg/JointTrajectoryPoint"](
            positions=np.array(p.positions),
            velocities=np.array(p.velocities),
            accelerations=np.array([]),
            effort=np.array([]),
            time_from_start=types["builtin_interfaces/msg/Duration"](
                *divmod(round(p.time_from_start_s * 1e9), 1_000_000_000)
            ),
        )
        for p in profile_trajectory(profile, ("axis",)).points
    ]
    trajectory = types[TRAJECTORY](
        header=header(stamp=time_msg(0, 0), frame_id=""), joint_names=["axis"], points=points
    )
    with BagWriter(path) as writer:
        topics = {
            "/fracpd_controller/joint_trajectory": TRAJECTORY,
            "/fracpd_controller/controller_state": ARRAY,
            "/joint_states": JOINT_STATE,
            "/effort_controller/commands": ARRAY,
            "/clock": CLOCK,
        }
        for topic, msgtype in topics.items():
            writer.add_topic(topic, msgtype)
        writer.write("/fracpd_controller/joint_trajectory", 0, _cdr(TRAJECTORY, trajectory))
        for k, t in enumerate(result.time_s):
            ns = round(float(t) * 1e9)
            stamp = time_msg(*divmod(ns, 1_000_000_000))
            row = [float(t), float(t), result.reference[k], result.reference_velocity[k]]
            row += [result.position[k], result.velocity[k], result.error[k], 0.0, 0.0, 0.0]
            row += [result.command[k], 0.0]
            state = types[ARRAY](layout=layout, data=np.array(row, dtype=np.float64))
            joints = types[JOINT_STATE](
                header=header(stamp=stamp, frame_id=""),
                name=["axis"],
                position=np.array([result.position[k]]),
                velocity=np.array([result.velocity[k]]),
                effort=np.array([result.command[k]]),
            )
            command = types[ARRAY](layout=empty, data=np.array([result.command[k]]))
            writer.write("/clock", ns, _cdr(CLOCK, types[CLOCK](stamp)))
            writer.write("/joint_states", ns + 1, _cdr(JOINT_STATE, joints))
            writer.write("/effort_controller/commands", ns + 2, _cdr(ARRAY, command))
            writer.write("/fracpd_controller/controller_state", ns + 3, _cdr(ARRAY, state))
        writer.set_custom_data(
            "fracpd.parameters", json.dumps({"/fracpd_controller": {"law": "pdd_half"}})
        )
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
