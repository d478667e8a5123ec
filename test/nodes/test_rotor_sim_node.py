"""rotor_sim_node in-process: the lockstep handshake, resends, the drive's command timeout."""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING, Any

from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from fracpd_ros.core import RotorParameters, RotorPlant
from fracpd_ros.nodes import common
from fracpd_ros.nodes.rotor_sim_node import RotorSimNode

if TYPE_CHECKING:
    from test.nodes.conftest import Probe

MS = 1_000_000


def start(probe: Probe, **params: Any) -> RotorSimNode:  # noqa: ANN401
    node = RotorSimNode(
        context=probe.context,
        parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
    )
    probe.add(node)
    return node


def command(stamp_ns: int, effort: float) -> JointState:
    msg = JointState(name=["rotor"], effort=[effort])
    msg.header.stamp = common.stamp_msg(stamp_ns)
    return msg


def stamps(states: list[JointState]) -> list[int]:
    return [common.stamp_ns(s.header.stamp) for s in states]


def at_sample(states: list[JointState], k: int) -> bool:
    return bool(states) and stamps(states)[-1] == k * 6 * MS


def test_lockstep_advances_one_sample_per_command_of_that_sample(probe: Probe) -> None:
    states = probe.listen(JointState, "/joint_states")
    clocks = probe.listen(Clock, "/clock")
    commands = probe.publisher(JointState, "/joint_commands", common.COMMAND_QOS)
    start(probe, mode="lockstep", resend_timeout=0.05)
    assert probe.spin_until(lambda: bool(states))  # sample 0 (re-published until answered)
    assert probe.spin_until(lambda: commands.get_subscription_count() > 0)
    plant = RotorPlant(RotorParameters(), 0.006)
    for k, effort in enumerate((0.3, -0.1, 0.2)):
        assert probe.spin_until(functools.partial(at_sample, states, k))
        commands.publish(command((k + 99) * 6 * MS, effort))  # the wrong sample: ignored
        probe.spin_for(0.01)
        assert stamps(states)[-1] == k * 6 * MS
        commands.publish(command(k * 6 * MS, effort))
        assert probe.spin_until(functools.partial(at_sample, states, k + 1))
        expected = plant.step(effort)
        assert (states[-1].position[0], states[-1].velocity[0]) == expected  # exact ZOH
        assert states[-1].effort[0] == effort  # the torque held over the last interval
    assert probe.spin_until(lambda: common.stamp_ns(clocks[-1].clock) == 18 * MS)


def test_lockstep_counts_unstamped_commands_and_re_publishes_a_state_without_answer(
    probe: Probe,
) -> None:
    states = probe.listen(JointState, "/joint_states")
    commands = probe.publisher(Float64MultiArray, "/effort_controller/commands", common.COMMAND_QOS)
    start(probe, mode="lockstep", resend_timeout=0.02)
    assert probe.spin_until(lambda: commands.get_subscription_count() > 0)
    probe.spin_for(0.2)
    assert len(states) >= 3  # sample 0, re-published every 20 ms
    assert set(stamps(states)) == {0}
    commands.publish(Float64MultiArray(data=[0.5]))
    assert probe.spin_until(lambda: stamps(states)[-1] == 6 * MS)
    assert states[-1].effort[0] == 0.5


def test_in_real_time_a_stale_command_gives_zero_torque(probe: Probe) -> None:
    states = probe.listen(JointState, "/joint_states", common.CONTROL_QOS)
    commands = probe.publisher(Float64MultiArray, "/effort_controller/commands", common.COMMAND_QOS)
    start(probe, command_timeout=0.1, state_rate=200.0, torque_limit=0.4)
    assert probe.spin_until(lambda: commands.get_subscription_count() > 0)
    commands.publish(Float64MultiArray(data=[0.7]))  # clamped by the drive to 0.4
    assert probe.spin_until(lambda: bool(states) and states[-1].effort[0] == 0.4, 2.0)
    moving = states[-1]
    assert probe.spin_until(lambda: states[-1].effort[0] == 0.0, 2.0)  # 0.1 s later
    later = states[-1]
    assert later.velocity[0] > moving.velocity[0] > 0.0  # it accelerated meanwhile
    # Stamps are the node's clock: the rotor was integrated over real elapsed time.
    assert common.stamp_ns(later.header.stamp) > common.stamp_ns(moving.header.stamp)


def test_bad_commands_are_rejected(probe: Probe) -> None:
    states = probe.listen(JointState, "/joint_states")
    commands = probe.publisher(Float64MultiArray, "/effort_controller/commands", common.COMMAND_QOS)
    start(probe, mode="lockstep", resend_timeout=0.05)
    assert probe.spin_until(lambda: commands.get_subscription_count() > 0)
    for bad in ([float("nan")], [0.1, 0.2]):
        commands.publish(Float64MultiArray(data=bad))
        probe.spin_for(0.05)
    assert set(stamps(states)) == {0}


def test_the_model_can_be_changed_at_run_time_and_bad_sets_are_refused(probe: Probe) -> None:
    states = probe.listen(JointState, "/joint_states", common.CONTROL_QOS)
    commands = probe.publisher(Float64MultiArray, "/effort_controller/commands", common.COMMAND_QOS)
    node = start(probe, command_timeout=5.0, state_rate=200.0)
    assert probe.spin_until(lambda: commands.get_subscription_count() > 0)
    commands.publish(Float64MultiArray(data=[1.0]))
    assert probe.spin_until(lambda: bool(states) and states[-1].effort[0] == 1.0, 2.0)
    refused = node.set_parameters([Parameter("inertia", value=0.0)])[0]
    assert not refused.successful
    assert "inertia=0.0" in refused.reason
    assert not node.set_parameters([Parameter("resend_timeout", value=1.0)])[0].successful
    assert node.set_parameters([Parameter("torque_limit", value=0.25)])[0].successful
    assert probe.spin_until(lambda: states[-1].effort[0] == 0.25, 2.0)  # re-clamped at once
