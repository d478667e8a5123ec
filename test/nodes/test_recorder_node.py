"""recorder_node as a process: signals, start errors, discovery, QoS, run metadata, load."""

from __future__ import annotations

import itertools
import json
import math
import os
import select
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pytest
import rclpy
from builtin_interfaces.msg import Duration
from rclpy.context import Context
from rclpy.duration import Duration as RclDuration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.utilities import try_shutdown
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from fracpd_ros.bag import BagReader
from fracpd_ros.bag.analysis import analyze_bag
from fracpd_ros.bringup import MonitorRecord, run_metrics
from fracpd_ros.core import Law
from fracpd_ros.core.parameters import DEFAULT_JOINTS
from fracpd_ros.core.trajectory import profile_trajectory
from fracpd_ros.nodes import common
from fracpd_ros.paper.reference import RUN_DURATION_S, TABLE3_GAINS
from fracpd_ros.paper.tables import paper_trajectory

if TYPE_CHECKING:
    from collections.abc import Callable, Iterator

    from rclpy.publisher import Publisher

# This module's DDS domains; other test modules use other ranges.
_DOMAINS = itertools.count(100)
STATE_TOPIC = "/fracpd_controller/controller_state"
TRAJECTORY_TOPIC = "/fracpd_controller/joint_trajectory"
RELIABLE_1 = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
BEST_EFFORT_1 = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
MATCH_TIMEOUT_S = 20.0
EXIT_TIMEOUT_S = 20.0


@pytest.fixture
def ros(monkeypatch: pytest.MonkeyPatch) -> Iterator[Node]:
    """A node in a DDS domain of its own (the recorder inherits the domain)."""
    domain = next(_DOMAINS)
    assert domain <= 140
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    context = Context()
    rclpy.init(context=context)
    node = Node("recorder_test", context=context)
    yield node
    node.destroy_node()
    try_shutdown(context=context)


def node_executable(name: str) -> str:
    found = shutil.which(name, path=str(Path(sys.executable).parent))
    assert found is not None, f"{name} is not installed next to {sys.executable}"
    return found


_STARTED: list[subprocess.Popen[str]] = []
"""Processes this module started; any still running after a test is killed."""


@pytest.fixture(autouse=True)
def _reap() -> Iterator[None]:
    yield
    while _STARTED:
        process = _STARTED.pop()
        if process.poll() is None:
            process.kill()
        process.communicate(timeout=EXIT_TIMEOUT_S)


def start_recorder(bag: Path, *params: str) -> subprocess.Popen[str]:
    args = ["-p", f"bag:={bag}", "-p", "discovery_interval:=0.05"]
    for param in params:
        args += ["-p", param]
    process = subprocess.Popen(
        [node_executable("recorder_node"), "--ros-args", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    _STARTED.append(process)
    return process


def wait_matched(*publishers: Publisher) -> None:
    deadline = time.monotonic() + MATCH_TIMEOUT_S
    while not all(p.get_subscription_count() for p in publishers):
        assert time.monotonic() < deadline, "the recorder did not subscribe"
        time.sleep(0.02)


def stop(recorder: subprocess.Popen[str], signum: int = signal.SIGINT) -> tuple[int, str]:
    recorder.send_signal(signum)
    _, stderr = recorder.communicate(timeout=EXIT_TIMEOUT_S)
    return recorder.returncode, stderr


def joint_state(k: int) -> JointState:
    message = JointState(name=["axis"], position=[0.001 * k], velocity=[1.0], effort=[0.0])
    message.header.stamp.nanosec = k
    return message


def publish(publisher: Publisher, make: Callable[[int], Any], count: int) -> None:
    for k in range(count):
        publisher.publish(make(k))
        time.sleep(0.0005)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_signal_closes_the_bag_cleanly(ros: Node, tmp_path: Path, signum: int) -> None:
    joints = ros.create_publisher(JointState, "/joint_states", RELIABLE_1)
    commands = ros.create_publisher(Float64MultiArray, "/effort_controller/commands", RELIABLE_1)
    recorder = start_recorder(tmp_path / "bag")
    wait_matched(joints, commands)
    publish(joints, joint_state, 300)
    publish(commands, lambda k: Float64MultiArray(data=[0.01 * k]), 300)
    time.sleep(0.5)
    status, stderr = stop(recorder, signum)
    assert status == 0, stderr
    assert "Traceback" not in stderr
    assert "closed" in stderr
    assert (tmp_path / "bag" / "metadata.yaml").is_file()
    with BagReader(tmp_path / "bag") as reader:
        info = reader.info
        stamps = [m.log_time_ns for m in reader.messages(["/joint_states"])]
    assert info.closed
    assert info.storage == "mcap"
    assert {t: i.message_count for t, i in info.topics.items()} == {
        "/joint_states": 300,
        "/effort_controller/commands": 300,
    }
    assert stamps == sorted(stamps)
    (offered,) = info.topics["/joint_states"].offered_qos
    assert offered.reliability.name == "RELIABLE"
    assert info.custom_data == {}  # no controller or trajectory node: nothing names the run


def test_late_topics_and_best_effort_publishers_are_recorded(ros: Node, tmp_path: Path) -> None:
    recorder = start_recorder(
        tmp_path / "bag", "storage:=sqlite3", "topics:=['/late', '/diagnostics']"
    )
    time.sleep(1.5)  # the recorder is up and polling before the topic exists
    late = ros.create_publisher(Float64MultiArray, "/late", BEST_EFFORT_1)
    wait_matched(late)
    publish(late, lambda k: Float64MultiArray(data=[float(k)]), 100)
    time.sleep(0.5)
    status, stderr = stop(recorder)
    assert status == 0, stderr
    with BagReader(tmp_path / "bag") as reader:
        assert reader.info.storage == "sqlite3"
        assert set(reader.info.topics) == {"/late"}  # /diagnostics never had a publisher
        # A reliable request would not match a best-effort publisher: nothing would arrive.
        assert reader.info.topics["/late"].message_count == 100


def test_reliable_subscribers_are_joined_before_any_publisher(ros: Node, tmp_path: Path) -> None:
    received: list[JointTrajectory] = []
    ros.create_subscription(JointTrajectory, "/goal", received.append, RELIABLE_1)
    recorder = start_recorder(tmp_path / "bag", "topics:=['/goal']")
    deadline = time.monotonic() + MATCH_TIMEOUT_S
    while len(ros.get_subscriptions_info_by_topic("/goal")) < 2:
        assert time.monotonic() < deadline, "the recorder did not join the subscribers"
        time.sleep(0.02)
    goal = ros.create_publisher(JointTrajectory, "/goal", RELIABLE_1)
    while goal.get_subscription_count() < 2:
        time.sleep(0.01)
    goal.publish(JointTrajectory(joint_names=["axis"]))  # sent once, as trajectory_node does
    time.sleep(0.5)
    status, stderr = stop(recorder)
    assert status == 0, stderr
    with BagReader(tmp_path / "bag") as reader:
        topic = reader.info.topics["/goal"]
    assert topic.message_count == 1
    assert topic.msgtype == "trajectory_msgs/msg/JointTrajectory"
    assert [q.reliability.name for q in topic.offered_qos] == ["RELIABLE"]


def test_sigkill_keeps_what_was_flushed(ros: Node, tmp_path: Path) -> None:
    joints = ros.create_publisher(JointState, "/joint_states", RELIABLE_1)
    recorder = start_recorder(tmp_path / "bag", "flush_interval:=0.2")
    wait_matched(joints)
    publish(joints, joint_state, 200)
    time.sleep(0.5)  # > 1.1 flush intervals
    recorder.kill()
    recorder.communicate(timeout=EXIT_TIMEOUT_S)
    assert not (tmp_path / "bag" / "metadata.yaml").exists()
    with BagReader(tmp_path / "bag") as reader:
        assert not reader.info.closed
        assert reader.info.topics["/joint_states"].message_count == 200


def record_states(
    ros: Node, tmp_path: Path, publish: Callable[[Publisher, subprocess.Popen[str]], None]
) -> tuple[int, str]:
    """Count in the bag of what ``publish`` sent with the nodes' QoS, once all acknowledged."""
    states = ros.create_publisher(Float64MultiArray, STATE_TOPIC, common.PUBLISHER_QOS)
    recorder = start_recorder(tmp_path / "bag", f"topics:=['{STATE_TOPIC}']")
    wait_matched(states)
    time.sleep(0.5)  # subscribed and spinning
    publish(states, recorder)
    assert states.wait_for_all_acked(RclDuration(seconds=10)), "the recorder did not acknowledge"
    status, stderr = stop(recorder)
    assert status == 0, stderr
    with BagReader(tmp_path / "bag") as reader:
        return reader.info.topics[STATE_TOPIC].message_count, stderr


def test_a_stalled_recorder_loses_nothing_of_the_nodes_publishers(
    ros: Node, tmp_path: Path
) -> None:
    # The nodes' publishers keep a history, so a reliable reader that stalls (here
    # SIGSTOP: a VM or scheduler stall) gets every sample re-sent once it runs again.
    def while_stopped(states: Publisher, recorder: subprocess.Popen[str]) -> None:
        recorder.send_signal(signal.SIGSTOP)
        try:
            for k in range(500):
                states.publish(Float64MultiArray(data=[float(k)]))
        finally:
            recorder.send_signal(signal.SIGCONT)

    recorded, stderr = record_states(ros, tmp_path, while_stopped)
    assert recorded == 500, stderr


def test_a_stop_writes_what_the_recorder_has_received(ros: Node, tmp_path: Path) -> None:
    # A burst the recorder cannot keep up with: when every sample is acknowledged
    # (in its DDS queue), part of the burst is still to be taken; the stop drains it.
    def burst(states: Publisher, _: subprocess.Popen[str]) -> None:
        for k in range(3000):
            states.publish(Float64MultiArray(data=[float(k)] * 100))

    recorded, stderr = record_states(ros, tmp_path, burst)
    assert recorded == 3000, stderr


def _run_start_error(bag: Path, *params: str) -> str:
    recorder = start_recorder(bag, *params)
    _, stderr = recorder.communicate(timeout=EXIT_TIMEOUT_S)
    assert recorder.returncode == 1
    assert "Traceback" not in stderr
    return stderr


def test_start_errors_exit_non_zero_with_a_clear_message(ros: Node, tmp_path: Path) -> None:
    (tmp_path / "existing").mkdir()
    assert "exists; a bag is never overwritten" in _run_start_error(tmp_path / "existing")
    (tmp_path / "file").write_text("")
    stderr = _run_start_error(tmp_path / "file" / "bag")
    assert "cannot create the bag: Not a directory" in stderr
    stderr = _run_start_error(tmp_path / "bag", "storage:=rosbag1")
    assert "parameter storage = 'rosbag1': must be one of mcap, sqlite3" in stderr
    assert not (tmp_path / "bag").exists()
    assert ros.get_subscriptions_info_by_topic("/joint_states") == []


def test_run_parameters_come_from_the_controller(ros: Node, tmp_path: Path) -> None:
    controller = Node(
        "fracpd_controller",
        context=ros.context,
        parameter_overrides=[
            Parameter("law", value="pd_mu"),
            Parameter("kp", value=0.25),
            Parameter("joints", value=["axis"]),
        ],
        automatically_declare_parameters_from_overrides=True,
    )
    executor = SingleThreadedExecutor(context=ros.context)
    executor.add_node(controller)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        recorder = start_recorder(tmp_path / "bag")
        deadline = time.monotonic() + MATCH_TIMEOUT_S
        while not controller.get_subscriptions_info_by_topic("/parameter_events"):
            assert time.monotonic() < deadline
            time.sleep(0.05)
        time.sleep(1.0)  # the recorder fetches the parameters once the services are up
        controller.set_parameters([Parameter("kp", value=0.3)])
        time.sleep(0.5)
        status, stderr = stop(recorder)
    finally:
        executor.shutdown()
        controller.destroy_node()
    assert status == 0, stderr
    with BagReader(tmp_path / "bag") as reader:
        custom = reader.info.custom_data
    parameters = json.loads(custom["fracpd.parameters"])
    assert set(parameters) == {"/fracpd_controller"}  # no trajectory node in this test
    assert parameters["/fracpd_controller"]["law"] == "pd_mu"
    assert parameters["/fracpd_controller"]["joints"] == ["axis"]
    assert parameters["/fracpd_controller"]["kp"] in {0.25, 0.3}  # before or after the change
    changes = json.loads(custom["fracpd.parameter_changes"])
    assert [c[1:] for c in changes] == [["/fracpd_controller", "kp", 0.3]]


def wait_ready(process: subprocess.Popen[str]) -> None:
    assert process.stdout is not None
    ready, _, _ = select.select([process.stdout], [], [], MATCH_TIMEOUT_S)
    assert ready, f"{process.args!r} did not report ready"
    assert process.stdout.readline().strip() == "ready"


def launch(argv: list[str], log: Path) -> subprocess.Popen[str]:
    """A node process with its output in ``log``."""
    with log.open("w") as stream:
        process = subprocess.Popen(argv, stdout=stream, stderr=stream, text=True)
    _STARTED.append(process)
    return process


def paper_goal() -> JointTrajectory:
    """The paper's trapezoid for the simulator's joint, as trajectory_node sends it."""
    trajectory = profile_trajectory(paper_trajectory(), DEFAULT_JOINTS)
    goal = JointTrajectory(joint_names=list(trajectory.joint_names))
    for point in trajectory.points:
        sec, nanosec = divmod(round(point.time_from_start_s * 1e9), 1_000_000_000)
        goal.points.append(
            JointTrajectoryPoint(
                positions=list(point.positions),
                velocities=list(point.velocities),
                time_from_start=Duration(sec=sec, nanosec=nanosec),
            )
        )
    return goal


class StateLog:
    """``~/controller_state`` rows of a run, as ``loop_monitor_node`` records them."""

    def __init__(self, node: Node) -> None:
        self.joints: list[str] = []
        self.fields: list[str] = []
        self.rows: list[list[float]] = []
        self.received_ns: list[int] = []
        self.messages = 0
        node.create_subscription(
            Float64MultiArray, STATE_TOPIC, self._on_state, QoSProfile(depth=10000)
        )

    def _on_state(self, message: Float64MultiArray) -> None:
        self.messages += 1
        self.joints = message.layout.dim[0].label.split(",")
        self.fields = message.layout.dim[1].label.split(",")
        tau = message.data[self.fields.index("trajectory_time")]
        if math.isfinite(tau) and tau >= 0.0:
            self.rows.append(list(message.data))
            self.received_ns.append(time.monotonic_ns())

    def record(self) -> MonitorRecord:
        """The run in ``loop_monitor_node``'s JSON layout (one joint)."""
        (joint,) = self.joints
        return MonitorRecord(
            joints=self.joints,
            fields=self.fields,
            rows={joint: self.rows},
            received_ns=self.received_ns,
        )

    def done(self, duration_s: float) -> bool:
        clock = self.fields.index("trajectory_time") if self.fields else 0
        return bool(self.rows) and self.rows[-1][clock] >= duration_s - 1e-9


@pytest.mark.parametrize("law", ["pd", "pd_mu", "pdd_half"])
def test_analysis_of_a_lockstep_bag_equals_the_loop_metrics(
    ros: Node, tmp_path: Path, law: str
) -> None:
    gains = {name.lower(): value for name, value in TABLE3_GAINS[law].items()}
    controller = {"law": law, "mode": "lockstep", "command_type": "joint_state", **gains}
    lines = ["fracpd_controller:", "  ros__parameters:", "    use_sim_time: true"]
    lines += [f"    {k}: {json.dumps(v)}" for k, v in controller.items()]
    params = tmp_path / "controller.yaml"
    params.write_text("\n".join(lines) + "\n")
    # The loop's own record of the run, kept here as loop_monitor_node keeps it.
    states = StateLog(ros)
    executor = SingleThreadedExecutor(context=ros.context)
    executor.add_node(ros)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    publishers = [
        launch(
            [node_executable("rotor_sim_node"), "--ros-args", "-p", "mode:=lockstep"],
            tmp_path / "rotor_sim.log",
        ),
        launch(
            [node_executable("controller_node"), "--ros-args", "--params-file", str(params)],
            tmp_path / "controller.log",
        ),
    ]
    topics = [STATE_TOPIC, TRAJECTORY_TOPIC]
    recorder = start_recorder(tmp_path / "bag", "use_sim_time:=true", f"ready_topics:={topics}")
    try:
        wait_ready(recorder)
        goal = ros.create_publisher(JointTrajectory, TRAJECTORY_TOPIC, RELIABLE_1)
        deadline = time.monotonic() + MATCH_TIMEOUT_S
        # Sent once, when the controller and the recorder listen and the states reach
        # this node (trajectory_node sends on its first match, maybe the recorder's).
        while goal.get_subscription_count() < 2 or not states.messages:
            assert time.monotonic() < deadline, "the loop did not come up"
            time.sleep(0.01)
        goal.publish(paper_goal())
        while not states.done(RUN_DURATION_S):
            assert time.monotonic() < deadline + 60.0, "the run did not finish"
            time.sleep(0.05)
    finally:
        for process in publishers:  # stopped first, as fracpd-bringup does
            process.send_signal(signal.SIGINT)
            process.wait(timeout=EXIT_TIMEOUT_S)
        status, stderr = stop(recorder)  # it writes what it still holds, then closes
        executor.shutdown()
    assert status == 0, stderr
    loop = run_metrics(states.record(), paper_trajectory(), RUN_DURATION_S)
    run = analyze_bag(tmp_path / "bag")
    assert run.law is Law(law)
    assert run.motion_source.startswith(TRAJECTORY_TOPIC)
    assert run.time_s.size == loop.samples, stderr  # the recorder's closing line has its counts
    np.testing.assert_allclose(
        list(run.metrics.as_dict().values()), list(loop.metrics.as_dict().values()), rtol=1e-3
    )


LOAD_RATE_HZ = 1000
LOAD_DURATION_S = 60
LOAD_TOPICS = (
    "/joint_states",
    "/effort_controller/commands",
    "/fracpd_controller/controller_state",
    "/clock",
)


def _cpu_s(pid: int) -> float:
    fields = (open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1]).split()  # noqa: PTH123, SIM115
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


@pytest.mark.slow
def test_load_four_topics_at_1khz_for_60s_loses_nothing(
    ros: Node, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    publishers = [
        ros.create_publisher(JointState, LOAD_TOPICS[0], RELIABLE_1),
        ros.create_publisher(Float64MultiArray, LOAD_TOPICS[1], RELIABLE_1),
        ros.create_publisher(Float64MultiArray, LOAD_TOPICS[2], RELIABLE_1),
        ros.create_publisher(Clock, LOAD_TOPICS[3], RELIABLE_1),
    ]
    recorder = start_recorder(tmp_path / "bag", f"topics:={list(LOAD_TOPICS)}")
    wait_matched(*publishers)
    state = Float64MultiArray(data=[0.5] * 9)
    command = Float64MultiArray(data=[0.1])
    clock = Clock()
    samples = LOAD_RATE_HZ * LOAD_DURATION_S
    cpu_start, wall_start = _cpu_s(recorder.pid), time.monotonic()
    for k in range(samples):
        due = wall_start + k / LOAD_RATE_HZ
        if (ahead := due - time.monotonic()) > 0:
            time.sleep(ahead)
        clock.clock.sec, clock.clock.nanosec = divmod(k * 1_000_000, 1_000_000_000)
        publishers[0].publish(joint_state(k))
        publishers[1].publish(command)
        publishers[2].publish(state)
        publishers[3].publish(clock)
    wall = time.monotonic() - wall_start
    time.sleep(1.5)  # let the recorder drain its queues
    cpu = _cpu_s(recorder.pid) - cpu_start
    status, stderr = stop(recorder)
    assert status == 0, stderr
    with BagReader(tmp_path / "bag") as reader:
        counts = {t: i.message_count for t, i in reader.info.topics.items()}
    with capsys.disabled():
        sys.stdout.write(
            f"\nrecorder load: {len(LOAD_TOPICS)} topics x {samples} messages in {wall:.1f} s "
            f"({len(LOAD_TOPICS) * samples / wall:.0f} msg/s), recorded {counts}, "
            f"recorder CPU {cpu:.1f} s = {100 * cpu / (wall + 1.5):.0f} % of one core\n"
        )
    assert wall < LOAD_DURATION_S * 1.05
    assert counts == dict.fromkeys(LOAD_TOPICS, samples)
