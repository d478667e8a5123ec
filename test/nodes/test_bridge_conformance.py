"""Hardware-bridge conformance: any node in ``rotor_sim_node``'s role honours the README's contract.

The node under test runs as a subprocess in real time; which one comes from the
environment (defaults: ``rotor_sim_node`` with its default parameters):

- ``FRACPD_BRIDGE_EXE``: executable name (looked up next to the Python first) or path;
- ``FRACPD_BRIDGE_ARGS``: extra ``--ros-args`` arguments, shell-quoted;
- ``FRACPD_BRIDGE_JOINTS`` (comma-separated), ``FRACPD_BRIDGE_STATE_RATE`` (Hz),
  ``FRACPD_BRIDGE_COMMAND_TIMEOUT`` (s): what the bridge declares, if it differs
  from ``rotor_sim_node``'s defaults.

Each test starts its own bridge in a DDS domain of its own (150-159) on the local host.
"""

from __future__ import annotations

import itertools
import math
import os
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Final

import numpy as np
import pytest
from numpy.testing import assert_allclose
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from fracpd_ros import topics
from fracpd_ros.loop.parameters import SIMULATOR_PARAMETERS, defaults
from fracpd_ros.nodes import common

if TYPE_CHECKING:
    from collections.abc import Iterator

    from rclpy.publisher import Publisher

    from test.nodes.conftest import Probe

_DEFAULTS: Final = defaults(SIMULATOR_PARAMETERS)
EXE: Final = os.environ.get("FRACPD_BRIDGE_EXE", "rotor_sim_node")
ARGS: Final = shlex.split(os.environ.get("FRACPD_BRIDGE_ARGS", ""))


def _setting(variable: str, parameter: str) -> str:
    """``variable`` from the environment, else ``rotor_sim_node``'s default of ``parameter``."""
    default = _DEFAULTS[parameter]
    fallback = ",".join(default) if isinstance(default, tuple) else str(default)
    return os.environ.get(variable, fallback)


JOINTS: Final = tuple(_setting("FRACPD_BRIDGE_JOINTS", "joints").split(","))
STATE_RATE_HZ: Final = float(_setting("FRACPD_BRIDGE_STATE_RATE", "state_rate"))
COMMAND_TIMEOUT_S: Final = float(_setting("FRACPD_BRIDGE_COMMAND_TIMEOUT", "command_timeout"))

_DOMAINS = itertools.count(150)
MAX_DOMAIN: Final = 159
START_TIMEOUT_S: Final = 20.0
STOP_TIMEOUT_S: Final = 10.0
EFFORT_NM: Final = 0.1
"""Commanded effort, well inside the paper's motor limit (3.4 N·m)."""
COMMAND_PERIOD_S: Final = 0.01
"""Command period of the tests, s (a fifth of the default command timeout)."""
RATE_WINDOW_S: Final = 2.0
MIN_RATE_FRACTION: Final = 0.5


@pytest.fixture
def domain_id(monkeypatch: pytest.MonkeyPatch) -> int:
    """A DDS domain of this test's own in 150-159 (overrides the loop tests' fixture)."""
    domain = next(_DOMAINS)
    assert domain <= MAX_DOMAIN, "more bridge tests than DDS domains set aside for them"
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return domain


def _executable() -> str:
    found = shutil.which(EXE, path=str(Path(sys.executable).parent)) or shutil.which(EXE)
    assert found is not None, f"FRACPD_BRIDGE_EXE={EXE!r} is neither installed nor on PATH"
    return found


class Bridge:
    """The node under test as a subprocess, and the probe's view of its topics."""

    def __init__(self, probe: Probe, log: Path) -> None:
        self.probe = probe
        self.log = log
        self.states: list[JointState] = probe.listen(JointState, topics.JOINT_STATES_TOPIC)
        self._array = probe.publisher(
            Float64MultiArray, topics.ARRAY_COMMAND_TOPIC, common.COMMAND_QOS
        )
        self._joint_state = probe.publisher(
            JointState, topics.STATE_COMMAND_TOPIC, common.COMMAND_QOS
        )

    def output(self) -> str:
        """The end of the bridge's log, for failure messages."""
        return self.log.read_text(errors="replace")[-2000:]

    def latest(self) -> JointState:
        """The newest joint state received."""
        assert self.states, f"no {topics.JOINT_STATES_TOPIC} received; bridge log:\n{self.output()}"
        return self.states[-1]

    def subscribed(self, topic: str) -> bool:
        """Whether some node subscribes ``topic`` (waiting up to 5 s for discovery)."""
        node = self.probe.node
        return self.probe.spin_until(lambda: bool(node.get_subscriptions_info_by_topic(topic)), 5.0)

    def command(self, effort_nm: float, duration_s: float, *, joint_state: bool = False) -> None:
        """Command ``effort_nm`` on all joints every :data:`COMMAND_PERIOD_S` for ``duration_s``."""
        publisher: Publisher = self._joint_state if joint_state else self._array
        deadline = time.monotonic() + duration_s
        while time.monotonic() < deadline:
            if joint_state:
                msg = JointState(name=list(JOINTS), effort=[effort_nm] * len(JOINTS))
                msg.header.stamp = self.probe.node.get_clock().now().to_msg()
                publisher.publish(msg)
            else:
                publisher.publish(Float64MultiArray(data=[effort_nm] * len(JOINTS)))
            self.probe.spin_for(COMMAND_PERIOD_S)


@pytest.fixture
def bridge(probe: Probe, tmp_path: Path, domain_id: int) -> Iterator[Bridge]:
    """The bridge, up (its first joint state arrived), in this test's domain."""
    assert os.environ["ROS_DOMAIN_ID"] == str(domain_id)
    log = tmp_path / "bridge.log"
    helper = Bridge(probe, log)
    argv = [_executable(), *(["--ros-args", *ARGS] if ARGS else [])]
    with log.open("w") as stream:
        process = subprocess.Popen(argv, stdout=stream, stderr=subprocess.STDOUT)
    try:
        up = probe.spin_until(lambda: bool(helper.states), START_TIMEOUT_S)
        assert up, f"{argv} published no joint state in {START_TIMEOUT_S} s:\n{helper.output()}"
        yield helper
    finally:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def test_joint_states_are_named_finite_stamped_and_at_the_state_rate(bridge: Bridge) -> None:
    first = len(bridge.states)
    bridge.probe.spin_for(RATE_WINDOW_S)
    window = bridge.states[first:]
    assert len(window) >= MIN_RATE_FRACTION * STATE_RATE_HZ * RATE_WINDOW_S, (
        f"{len(window)} joint states in {RATE_WINDOW_S} s at a declared {STATE_RATE_HZ:g} Hz"
    )
    for msg in window:
        assert tuple(msg.name) == JOINTS
        for field in (msg.position, msg.velocity, msg.effort):
            assert len(field) == len(JOINTS)
            assert all(math.isfinite(v) for v in field), msg
    stamps = np.array([common.stamp_ns(msg.header.stamp) for msg in window])
    assert stamps[0] > 0
    assert np.all(np.diff(stamps) > 0), "joint-state stamps must increase strictly"


def test_qos_is_reliable_out_and_the_effort_command_is_subscribed(bridge: Bridge) -> None:
    node = bridge.probe.node
    publishers = [
        info
        for info in node.get_publishers_info_by_topic(topics.JOINT_STATES_TOPIC)
        if info.node_name != node.get_name()
    ]
    assert publishers, f"nobody publishes {topics.JOINT_STATES_TOPIC}"
    for info in publishers:
        qos: QoSProfile = info.qos_profile
        assert qos.reliability == ReliabilityPolicy.RELIABLE, info
    assert bridge.subscribed(topics.ARRAY_COMMAND_TOPIC), (
        f"nobody subscribes {topics.ARRAY_COMMAND_TOPIC}"
    )


def _applies_and_accelerates(bridge: Bridge, *, joint_state: bool) -> None:
    for sign in (1.0, -1.0):
        bridge.command(sign * EFFORT_NM, 0.1, joint_state=joint_state)
        before = bridge.latest()
        bridge.command(sign * EFFORT_NM, 0.2, joint_state=joint_state)
        after = bridge.latest()
        assert_allclose(after.effort, [sign * EFFORT_NM] * len(JOINTS), rtol=1e-9)
        gained = np.subtract(after.velocity, before.velocity)
        assert np.all(sign * gained > 0), f"effort {sign * EFFORT_NM} N·m: Δω = {gained} rad/s"


def test_an_array_command_is_applied_and_zeroed_after_the_command_timeout(bridge: Bridge) -> None:
    _applies_and_accelerates(bridge, joint_state=False)
    bridge.probe.spin_for(2 * COMMAND_TIMEOUT_S + 0.1)
    assert_allclose(bridge.latest().effort, [0.0] * len(JOINTS), atol=0.0)


def test_a_joint_state_command_is_applied_too(bridge: Bridge) -> None:
    if not bridge.subscribed(topics.STATE_COMMAND_TOPIC):
        pytest.skip(f"the bridge does not take JointState commands on {topics.STATE_COMMAND_TOPIC}")
    _applies_and_accelerates(bridge, joint_state=True)
