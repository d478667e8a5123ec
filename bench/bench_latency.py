"""Latency from a joint-state publish to the effort command arriving: controller vs bare rclpy.

One pinger node (this process) publishes ``sensor_msgs/JointState`` on
``/joint_states`` with increasing stamps and waits for the
``std_msgs/Float64MultiArray`` on ``/effort_controller/commands``; the
responder runs in another process and is, alternately, ``controller_node``
(``mode:=lockstep``: one command per new state stamp) and a bare rclpy node
that answers each state with a one-value array, same message types, same QoS
(publishers reliable keep-last 1, subscriptions best effort keep-last 1), same
executor (``SingleThreadedExecutor``). Rounds alternate between the two so both
see the same machine load; medians and p99 are over all rounds, and the ratio
is also given round by round (a new responder process each time: on a small
VM the latency of a process pair varies by up to 2x from one start to the next).

Run: ``.venv/bin/python bench/bench_latency.py [--samples N] [--rounds R]``.
Target: controller median <= 1.5 x bare median.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.utilities import try_shutdown
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from fracpd_ros.nodes.common import (
    COMMAND_QOS,
    CONTROL_QOS,
    PUBLISHER_QOS,
    stamp_msg,
)
from fracpd_ros.topics import ARRAY_COMMAND_TOPIC, JOINT_STATES_TOPIC

SAMPLE_TIME_NS = 6_000_000
MATCH_TIMEOUT_S = 30.0
REPLY_TIMEOUT_S = 0.5
WARMUP = 200


def bare_responder() -> None:
    """The baseline: answer every joint state with a one-value command."""
    rclpy.init()
    node = Node("bare_responder")
    publisher = node.create_publisher(Float64MultiArray, ARRAY_COMMAND_TOPIC, COMMAND_QOS)

    def answer(msg: JointState) -> None:
        publisher.publish(Float64MultiArray(data=[msg.position[0]]))

    node.create_subscription(JointState, JOINT_STATES_TOPIC, answer, CONTROL_QOS)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        try_shutdown()


class Pinger(Node):
    """Publishes a state, times the command that answers it."""

    def __init__(self) -> None:
        super().__init__("latency_pinger")
        self._publisher = self.create_publisher(JointState, JOINT_STATES_TOPIC, PUBLISHER_QOS)
        self.create_subscription(
            Float64MultiArray, ARRAY_COMMAND_TOPIC, self._on_command, CONTROL_QOS
        )
        self._sent_ns = 0
        self._waiting = False
        self._sample = 0
        self.latencies_s: list[float] = []

    @property
    def matched(self) -> bool:
        """Whether the responder's subscription is matched."""
        return self._publisher.get_subscription_count() > 0

    def ping(self) -> None:
        """Publish the next sample's state."""
        self._sample += 1
        message = JointState(name=["rotor"], position=[0.0], velocity=[0.0], effort=[0.0])
        message.header.stamp = stamp_msg(self._sample * SAMPLE_TIME_NS)
        self._waiting = True
        self._sent_ns = time.perf_counter_ns()
        self._publisher.publish(message)

    def _on_command(self, _msg: Float64MultiArray) -> None:
        if self._waiting:
            self.latencies_s.append((time.perf_counter_ns() - self._sent_ns) / 1e9)
            self._waiting = False

    def run(self, executor: SingleThreadedExecutor, count: int) -> list[float]:
        """``count`` timed round trips (after a warm-up); their latencies in s."""
        deadline = time.monotonic() + MATCH_TIMEOUT_S
        while not self.matched and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        start = len(self.latencies_s)
        while len(self.latencies_s) - start < count + WARMUP:
            self.ping()
            sent = time.monotonic()
            while self._waiting and time.monotonic() - sent < REPLY_TIMEOUT_S:
                executor.spin_once(timeout_sec=REPLY_TIMEOUT_S)
            if time.monotonic() > deadline + 120.0:
                msg = "responder stopped answering"
                raise RuntimeError(msg)
        return self.latencies_s[start + WARMUP :]


def _responder(kind: str) -> subprocess.Popen[bytes]:
    if kind == "bare":
        argv = [sys.executable, __file__, "--bare-responder"]
    else:
        found = shutil.which("controller_node", path=str(Path(sys.executable).parent))
        if found is None:
            msg = "controller_node not found next to the Python interpreter (make venv)"
            raise RuntimeError(msg)
        argv = [found, "--ros-args", "-p", "mode:=lockstep", "--log-level", "warn"]
    return subprocess.Popen(argv)  # noqa: S603 - fixed argv


def _quantile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def main() -> int:
    """Measure both responders in alternating rounds and print medians, p99 and the ratio."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=500, help="round trips per round")
    parser.add_argument("--rounds", type=int, default=10, help="rounds per responder")
    parser.add_argument("--bare-responder", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.bare_responder:
        bare_responder()
        return 0
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.setdefault("ROS_DOMAIN_ID", "91")
    rclpy.init()
    pinger = Pinger()
    executor = SingleThreadedExecutor()
    executor.add_node(pinger)
    results: dict[str, list[float]] = {"bare": [], "controller": []}
    ratios: list[float] = []
    try:
        for _ in range(args.rounds):
            medians = {}
            for kind, values in list(results.items()):
                process = _responder(kind)
                try:
                    latencies = pinger.run(executor, args.samples)
                finally:
                    process.send_signal(2)
                    process.wait(timeout=30)
                results[kind] = values + latencies
                medians[kind] = statistics.median(latencies)
            ratios.append(medians["controller"] / medians["bare"])
    finally:
        node: Node = pinger  # mypy excludes rclpy's untyped calls only when made through Node
        node.destroy_node()
        try_shutdown()
    print(
        f"latency, joint-state publish -> command arrival ({sys.platform}, "
        f"{args.rounds} x {args.samples} round trips each)"
    )
    for kind, values in results.items():
        print(
            f"  {kind:10s} median {statistics.median(values) * 1e6:7.1f} us   "
            f"p99 {_quantile(values, 0.99) * 1e6:7.1f} us"
        )
    ratio = statistics.median(results["controller"]) / statistics.median(results["bare"])
    print(f"  ratio controller/bare at the median: {ratio:.2f} (target <= 1.5)")
    print(
        f"  per round (paired, a new responder each time): median "
        f"{statistics.median(ratios):.2f}, range {min(ratios):.2f}-{max(ratios):.2f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
