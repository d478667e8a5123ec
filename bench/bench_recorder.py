"""Aggregate message rate recorder_node sustains without loss (target >= 5,000 msg/s).

Publishes on 4 topics (JointState, two Float64MultiArray, Clock; reliable) at
increasing aggregate rates for ``STEP_S`` each, into a fresh recorder process per
rate, and counts what the bag holds. Two publisher histories: keep-last 1 (the
project's publishers) and keep-last 100 (a writer that can re-send more of what
the reader has not acknowledged). Reports, per rate, the loss and the recorder's
CPU use (one core = 100 %), and the rate up to which no step lost anything.
Other load on the machine makes losses appear earlier: run it on an idle
machine. DDS stays on this machine (LOCALHOST, domain 139).

Run: ``.venv/bin/python bench/bench_recorder.py [RATE ...]``
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_DOMAIN_ID"] = "139"

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.utilities import try_shutdown
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from fracpd_ros import topics
from fracpd_ros.bag import BagReader

TOPICS = (
    topics.JOINT_STATES_TOPIC,
    topics.ARRAY_COMMAND_TOPIC,
    topics.CONTROLLER_STATE_TOPIC,
    topics.CLOCK_TOPIC,
)
RATES = (4000, 6000, 8000, 10000, 12000, 16000)
PUBLISHER_DEPTHS = (1, 100)
STEP_S = 10.0
TICK_S = 0.001
DRAIN_S = 2.0


def cpu_s(pid: int) -> float:
    """User + system CPU time of process ``pid``, s."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def run_step(node: Node, rate: int, depth: int, bag: Path) -> tuple[int, int, float, float]:
    """Messages published and recorded at ``rate`` msg/s, recorder CPU % and the wall time, s."""
    qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)
    types = (JointState, Float64MultiArray, Float64MultiArray, Clock)
    publishers = [node.create_publisher(t, n, qos) for t, n in zip(types, TOPICS, strict=True)]
    recorder = subprocess.Popen(  # noqa: S603 - our own node, fixed arguments
        [
            sys.executable,
            "-m",
            "fracpd_ros.nodes.recorder_node",
            "--ros-args",
            "-p",
            f"bag:={bag}",
            "-p",
            f"topics:={list(TOPICS)}",
        ],
        stderr=subprocess.DEVNULL,
    )
    while not all(p.get_subscription_count() for p in publishers):
        if recorder.poll() is not None:
            msg = f"recorder_node exited with status {recorder.returncode} before subscribing"
            raise RuntimeError(msg)
        time.sleep(0.02)
    messages = (
        JointState(name=["axis"], position=[0.0], velocity=[0.0], effort=[0.0]),
        Float64MultiArray(data=[0.1]),
        Float64MultiArray(data=[0.5] * 9),
        Clock(),
    )
    per_tick = rate * TICK_S / len(TOPICS)
    ticks = round(STEP_S / TICK_S)
    sent = 0
    cpu0, start = cpu_s(recorder.pid), time.monotonic()
    for tick in range(ticks):
        if (ahead := start + tick * TICK_S - time.monotonic()) > 0:
            time.sleep(ahead)
        burst = round((tick + 1) * per_tick) - round(tick * per_tick)
        for _ in range(burst):
            for publisher, message in zip(publishers, messages, strict=True):
                publisher.publish(message)
        sent += burst * len(TOPICS)
    wall = time.monotonic() - start
    time.sleep(DRAIN_S)
    cpu = cpu_s(recorder.pid) - cpu0
    recorder.send_signal(signal.SIGINT)
    recorder.wait(timeout=30)
    for publisher in publishers:
        node.destroy_publisher(publisher)
    with BagReader(bag) as reader:
        recorded = reader.info.message_count
    return sent, recorded, 100.0 * cpu / (wall + DRAIN_S), wall


def main() -> None:
    """Run every rate (or those given on the command line) and print the table."""
    rates = [int(a) for a in sys.argv[1:]] or list(RATES)
    rclpy.init()
    node = Node("bench_recorder_publisher")
    header = ("publisher", "rate msg/s", "sent", "recorded", "lost", "achieved", "CPU %")
    print(" ".join(f"{h:>10}" for h in header))
    with tempfile.TemporaryDirectory() as scratch:
        for depth in PUBLISHER_DEPTHS:
            best = previous = 0
            for step, rate in enumerate(rates):
                bag = Path(scratch) / f"depth{depth}_step{step}_{rate}"
                sent, recorded, cpu, wall = run_step(node, rate, depth, bag)
                row = (f"keep-last {depth}", rate, sent, recorded, sent - recorded)
                print(
                    " ".join(f"{v:>10}" for v in row) + f" {sent / wall:>10.0f} {cpu:>10.0f}",
                    flush=True,
                )
                if recorded == sent and best == previous:
                    best = rate
                previous = rate
            print(
                f"keep-last {depth}: loss-free up to {best} msg/s (every rate up to it lost "
                "nothing; target 5000)"
            )
    node.destroy_node()
    try_shutdown()


if __name__ == "__main__":
    main()
