"""recorder_node as a process: signals, start errors, discovery, QoS, run metadata, load."""

from __future__ import annotations

import itertools
import json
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

import pytest
import rclpy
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
from trajectory_msgs.msg import JointTrajectory

from fracpd_ros.bag import BagReader
from fracpd_ros.nodes import common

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


def read_lines(process: subprocess.Popen[str], pending: list[str]) -> list[str]:
    """The complete lines the process has printed since the last call (no waiting)."""
    assert process.stdout is not None
    lines = []
    while select.select([process.stdout], [], [], 0.0)[0]:
        chunk = os.read(process.stdout.fileno(), 4096).decode()
        if not chunk:
            break
        *complete, pending[0] = (pending[0] + chunk).split("\n")
        lines += complete
    return lines


def record_until_finished(
    recorder: subprocess.Popen[str], publish_next: Callable[[], None]
) -> tuple[list[str], float]:
    """Publish until the recorder says ``finished``; its lines and how long it took to exit."""
    lines: list[str] = []
    pending = [""]
    deadline = time.monotonic() + MATCH_TIMEOUT_S
    while not any(line.startswith("finished") for line in lines):
        assert time.monotonic() < deadline, f"the recorder did not finish: {lines}"
        assert recorder.poll() is None, recorder.communicate()
        publish_next()
        time.sleep(0.002)
        lines += read_lines(recorder, pending)
    stopped = time.monotonic()
    out, _ = recorder.communicate(timeout=EXIT_TIMEOUT_S)
    return lines + (pending[0] + out).split(), time.monotonic() - stopped


def test_a_duration_from_a_topic_stops_the_recorder_by_itself(ros: Node, tmp_path: Path) -> None:
    # The span starts with the first message on duration_from; the recorder then says
    # started / finished <wall s>, takes what it still holds once the publishers stop,
    # closes the bag and exits 0.
    joints = ros.create_publisher(JointState, "/joint_states", RELIABLE_1)
    goal = ros.create_publisher(JointTrajectory, TRAJECTORY_TOPIC, RELIABLE_1)
    recorder = start_recorder(
        tmp_path / "bag",
        f"topics:=['/joint_states', '{TRAJECTORY_TOPIC}']",
        "duration:=0.5",
        f"duration_from:={TRAJECTORY_TOPIC}",
    )
    wait_matched(joints, goal)
    publish(joints, joint_state, 200)  # 0.1 s or more before the span starts
    goal.publish(JointTrajectory(joint_names=["axis"]))
    sent = itertools.count(200)
    lines, exit_s = record_until_finished(recorder, lambda: joints.publish(joint_state(next(sent))))
    assert recorder.returncode == 0
    assert lines[:2] == ["started", lines[1]]
    assert lines[1].startswith("finished ")
    assert 0.5 <= float(lines[1].split()[1]) < 0.8  # the span's wall time
    assert exit_s < 1.0  # quiet topics end the drain at once
    with BagReader(tmp_path / "bag") as reader:
        assert reader.info.closed
        counts = {t: i.message_count for t, i in reader.info.topics.items()}
    assert counts[TRAJECTORY_TOPIC] == 1
    assert counts["/joint_states"] == next(sent)  # every state sent, before and after


def test_under_sim_time_a_duration_starts_with_the_first_clock(ros: Node, tmp_path: Path) -> None:
    clock = ros.create_publisher(Clock, "/clock", RELIABLE_1)
    recorder = start_recorder(
        tmp_path / "bag", "topics:=['/clock']", "use_sim_time:=true", "duration:=2.0"
    )
    wait_matched(clock)
    ticks = itertools.count(1000)  # sim time starts at 1000 s, 10 ms per tick

    def tick() -> None:
        message = Clock()
        message.clock.sec, message.clock.nanosec = divmod(next(ticks) * 10_000_000, 10**9)
        clock.publish(message)

    lines, _ = record_until_finished(recorder, tick)
    assert recorder.returncode == 0
    assert lines[0] == "started"
    # 2 s of sim time at 10 ms a tick is 200 ticks; at 2 ms of wall time each, about 0.4 s.
    assert float(lines[1].split()[1]) < 1.5
    with BagReader(tmp_path / "bag") as reader:
        assert reader.info.topics["/clock"].message_count >= 200


def test_a_bad_duration_is_refused_before_the_bag_is_made(tmp_path: Path) -> None:
    for params, message in (
        (("duration:=-1.0",), "parameter duration = -1.0: must be a finite time >= 0 s"),
        (("duration:=1.0", "duration_from:=/nowhere"), "duration_from = '/nowhere': not in"),
    ):
        recorder = start_recorder(tmp_path / "bag", *params)
        _, stderr = recorder.communicate(timeout=EXIT_TIMEOUT_S)
        assert recorder.returncode == 1
        assert message in stderr
        assert not (tmp_path / "bag").exists()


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
