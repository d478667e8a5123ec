"""trajectory_node in-process: one trajectory, sent when a subscriber is matched."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import pytest
from rclpy.parameter import Parameter
from trajectory_msgs.msg import JointTrajectory

from fracpd_ros.core import TrapezoidalProfile
from fracpd_ros.loop.trajectory import profile_trajectory
from fracpd_ros.nodes import common
from fracpd_ros.nodes.trajectory_node import TrajectoryNode

if TYPE_CHECKING:
    from test.nodes.conftest import Probe

TOPIC = "/fracpd_controller/joint_trajectory"


def start(probe: Probe, **params: Any) -> TrajectoryNode:  # noqa: ANN401
    node = TrajectoryNode(
        context=probe.context,
        parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
    )
    probe.add(node)
    return node


def test_the_trapezoid_is_sent_once_as_its_breakpoints_stamped_start_now(probe: Probe) -> None:
    received = probe.listen(JointTrajectory, TOPIC, common.PUBLISHER_QOS)
    node = start(probe, alpha=0.25, t_fin=2.0, theta_r=-40.0, exit_after_send=True)
    assert probe.spin_until(lambda: node.finished and bool(received))
    probe.spin_for(0.2)
    assert len(received) == 1
    msg = received[0]
    assert common.stamp_ns(msg.header.stamp) == 0
    expected = profile_trajectory(TrapezoidalProfile(0.25, 2.0, -40.0), ("rotor",))
    assert list(msg.joint_names) == ["rotor"]
    assert [common.stamp_ns(p.time_from_start) / 1e9 for p in msg.points] == [0.0, 0.5, 1.5, 2.0]
    for sent, point in zip(msg.points, expected.points, strict=True):
        assert tuple(sent.positions) == point.positions
        assert tuple(sent.velocities) == point.velocities
    assert msg.points[-1].positions[0] == -40.0


def test_a_delayed_step_is_stamped_in_the_future(probe: Probe) -> None:
    received = probe.listen(JointTrajectory, TOPIC, common.PUBLISHER_QOS)
    before = probe.node.get_clock().now().nanoseconds
    start(probe, profile="step", theta_r=1.5, start_delay=2.0, joints=["a", "b"])
    assert probe.spin_until(lambda: bool(received))
    msg = received[0]
    assert len(msg.points) == 1
    assert list(msg.points[0].positions) == [1.5, 1.5]
    assert common.stamp_ns(msg.header.stamp) - before == pytest.approx(2e9, abs=0.5e9)
