"""controller_node in-process: parameters, lockstep answers, watchdog, bad input, state topic."""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from fracpd_ros.core import ControllerConfig, FractionalController, Gains, Law
from fracpd_ros.loop.controller_state import STATE_FIELDS
from fracpd_ros.nodes import common
from fracpd_ros.nodes.controller_node import ControllerNode
from fracpd_ros.paper import reference

if TYPE_CHECKING:
    from collections.abc import Callable

    from test.nodes.conftest import Probe

CONFIG = Path(__file__).resolve().parents[2] / "config"
MS = 1_000_000
COMMANDS = "/effort_controller/commands"
STATE_COMMANDS = "/joint_commands"


def joint_state(
    stamp_ns: int, names: list[str], position: list[float], velocity: list[float]
) -> JointState:
    msg = JointState(name=names, position=position, velocity=velocity)
    msg.header.stamp = common.stamp_msg(stamp_ns)
    return msg


def start(probe: Probe, **params: Any) -> ControllerNode:  # noqa: ANN401
    node = ControllerNode(
        context=probe.context,
        parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
    )
    probe.add(node)
    return node


def matched(probe: Probe, publisher: Any) -> None:  # noqa: ANN401
    assert probe.spin_until(lambda: publisher.get_subscription_count() > 0)


@pytest.mark.parametrize("law", reference.LAWS)
def test_the_config_files_load_table_3(
    probe_with_args: Callable[[list[str]], Probe], law: Law
) -> None:
    probe = probe_with_args(["--ros-args", "--params-file", str(CONFIG / f"{law}.yaml")])
    node = ControllerNode(context=probe.context)
    probe.add(node)
    gains = node._bank.config.gains  # noqa: SLF001 - what the law runs with
    assert gains.law.value == law
    assert gains == reference.TABLE3_GAINS[law]
    config = node._bank.config  # noqa: SLF001
    assert (config.sample_time_s, config.memory, config.friction_kf) == (0.006, 6, 1.45e-3)


def test_an_invalid_set_is_rejected_with_a_reason_and_nothing_changes(probe: Probe) -> None:
    node = start(probe)
    before = node._bank.config  # noqa: SLF001
    cases = [
        ([Parameter("kp", value=0.0)], r"kp=0.0: must be in (0, inf)"),
        ([Parameter("law", value="pid")], "law='pid': must be one of pd, pd_mu, pdd_half"),
        (
            [Parameter("gain_form", value="dimensionless"), Parameter("inertia", value=0.0)],
            "inertia=0.0",
        ),
        ([Parameter("mu", value=2.5)], "mu"),  # out of the declared range
        ([Parameter("sample_time", value=0.001)], "read-only"),
    ]
    for parameters, reason in cases:
        result = node.set_parameters_atomically(parameters)
        assert not result.successful
        assert reason in result.reason
    assert node._bank.config == before  # noqa: SLF001
    assert node.get_parameter("kp").value == 0.25
    assert node.get_parameter("law").value == "pdd_half"
    assert node.get_parameter("gain_form").value == "dimensional"


def test_a_retune_is_applied_without_a_torque_jump(probe: Probe) -> None:
    node = start(probe, mode="lockstep", retune_transfer_samples=5)
    states = probe.publisher(JointState, "/joint_states", common.PUBLISHER_QOS)
    commands = probe.listen(Float64MultiArray, COMMANDS)
    matched(probe, states)
    old = ControllerConfig(
        Gains.pdd_half(0.25, 3.527e-2, 0.127), friction_kf=1.45e-3, effort_limit=3.4
    )
    mirror = FractionalController(old)
    positions = [0.0] + [-0.05 * k for k in range(1, 16)]  # the hold is 0: a growing error
    for k, position in enumerate(positions):
        if k == 8:
            assert node.set_parameters([Parameter("kp", value=0.5)])[0].successful
            mirror.reconfigure(
                old.with_gains(Gains.pdd_half(0.5, 3.527e-2, 0.127)), transfer_samples=5
            )
        states.publish(joint_state((k + 1) * 6 * MS, ["rotor"], [position], [0.0]))
        assert probe.spin_until(functools.partial(_has, commands, k + 1))
        assert commands[-1].data[0] == pytest.approx(
            mirror.update(0.0, 0.0, position, 0.0).effort, abs=1e-12
        )
    jump_at_retune = abs(commands[8].data[0] - commands[7].data[0])
    jump_before = abs(commands[7].data[0] - commands[6].data[0])
    assert jump_at_retune < 1.5 * jump_before


def test_lockstep_answers_each_stamp_once_and_repeats_for_a_resend(probe: Probe) -> None:
    start(probe, mode="lockstep", command_type="joint_state")
    states = probe.publisher(JointState, "/joint_states", common.PUBLISHER_QOS)
    commands = probe.listen(JointState, STATE_COMMANDS)
    rows = probe.listen(Float64MultiArray, "/fracpd_controller/controller_state")
    matched(probe, states)
    states.publish(joint_state(6 * MS, ["rotor"], [0.0], [0.0]))
    assert probe.spin_until(lambda: len(commands) == 1)
    states.publish(joint_state(12 * MS, ["rotor"], [-0.5], [0.0]))
    assert probe.spin_until(lambda: len(commands) == 2 and len(rows) == 2)
    # The same stamp again (a resend), even with other values: the cached answer, no update.
    states.publish(joint_state(12 * MS, ["rotor"], [-3.0], [1.0]))
    assert probe.spin_until(lambda: len(commands) == 3)
    states.publish(joint_state(6 * MS, ["rotor"], [0.0], [0.0]))  # older: ignored
    probe.spin_for(0.2)
    assert len(commands) == 3
    assert len(rows) == 2
    assert list(commands[2].effort) == list(commands[1].effort)
    assert [common.stamp_ns(c.header.stamp) for c in commands] == [6 * MS, 12 * MS, 12 * MS]
    assert list(commands[1].name) == ["rotor"]


def test_the_watchdog_zeroes_the_effort_reports_an_error_and_recovers(probe: Probe) -> None:
    start(probe, state_timeout=0.05, law="pd")
    states = probe.publisher(JointState, "/joint_states", common.PUBLISHER_QOS)
    goals = probe.publisher(
        JointTrajectory, "/fracpd_controller/joint_trajectory", common.PUBLISHER_QOS
    )
    commands = probe.listen(Float64MultiArray, COMMANDS, common.CONTROL_QOS)
    diagnostics = probe.listen(DiagnosticArray, "/diagnostics")
    matched(probe, states)
    matched(probe, goals)
    clock = probe.node.get_clock()

    def feed(seconds: float) -> None:
        end = clock.now().nanoseconds + round(seconds * 1e9)
        while clock.now().nanoseconds < end:
            states.publish(joint_state(clock.now().nanoseconds, ["rotor"], [0.0], [0.0]))
            probe.spin_for(0.004)

    feed(0.1)
    goals.publish(
        JointTrajectory(joint_names=["rotor"], points=[JointTrajectoryPoint(positions=[1.0])])
    )
    feed(0.3)
    assert commands[-1].data[0] == pytest.approx(0.25 * 1.0)  # K_p e at rest
    seen = len(diagnostics)
    probe.spin_for(0.2)  # no joint states: the watchdog trips
    assert commands[-1].data[0] == 0.0
    assert probe.spin_until(lambda: DiagnosticStatus.ERROR in _levels(diagnostics[seen:]), 3.0)
    assert "no joint state within 0.05 s for rotor" in diagnostics[-1].status[0].message
    feed(0.3)
    assert commands[-1].data[0] > 0.1  # controlling again
    seen = len(diagnostics)
    feed(1.2)
    assert DiagnosticStatus.ERROR not in _levels(diagnostics[seen:])


def _levels(messages: list[DiagnosticArray]) -> list[bytes]:
    return [m.status[0].level for m in messages if m.status[0].name.startswith("fracpd_controller")]


def _has(messages: list[Any], count: int) -> bool:
    return len(messages) == count


def _reported(messages: list[DiagnosticArray], text: str) -> bool:
    return bool(messages) and text in messages[-1].status[0].message


@pytest.mark.parametrize(
    "bad",
    [
        joint_state(6 * MS, ["rotor"], [math.nan], [0.0]),
        joint_state(6 * MS, ["rotor"], [0.0, 1.0], [0.0]),
        joint_state(6 * MS, ["rotor"], [0.0], []),
    ],
    ids=["nan", "lengths", "no-velocity"],
)
def test_bad_joint_states_are_rejected_and_nothing_is_published(
    probe: Probe, bad: JointState
) -> None:
    start(probe, mode="lockstep")
    states = probe.publisher(JointState, "/joint_states", common.PUBLISHER_QOS)
    commands = probe.listen(Float64MultiArray, COMMANDS)
    diagnostics = probe.listen(DiagnosticArray, "/diagnostics")
    matched(probe, states)
    states.publish(bad)
    assert probe.spin_until(lambda: _reported(diagnostics, "1 rejected states"), 3.0)
    assert commands == []
    status = diagnostics[-1].status[0]
    assert status.level == DiagnosticStatus.WARN
    assert "1 rejected states" in status.message
    states.publish(joint_state(12 * MS, ["rotor"], [0.0], [0.0]))
    assert probe.spin_until(lambda: len(commands) == 1)
    assert all(math.isfinite(v) for c in commands for v in c.data)


def test_an_invalid_trajectory_is_rejected_and_the_hold_goes_on(probe: Probe) -> None:
    start(probe, mode="lockstep")
    states = probe.publisher(JointState, "/joint_states", common.PUBLISHER_QOS)
    goals = probe.publisher(
        JointTrajectory, "/fracpd_controller/joint_trajectory", common.PUBLISHER_QOS
    )
    commands = probe.listen(Float64MultiArray, COMMANDS)
    diagnostics = probe.listen(DiagnosticArray, "/diagnostics")
    matched(probe, goals)
    bad = JointTrajectory(
        joint_names=["rotor"],
        points=[
            JointTrajectoryPoint(positions=[1.0], time_from_start=Duration(nanosec=2 * 10**8)),
            JointTrajectoryPoint(positions=[2.0], time_from_start=Duration(nanosec=10**8)),
        ],
    )
    goals.publish(bad)
    assert probe.spin_until(lambda: _reported(diagnostics, "1 rejected trajectories"), 3.0)
    assert "must be strictly greater" in diagnostics[-1].status[0].message
    goals.publish(
        JointTrajectory(joint_names=["elbow"], points=[JointTrajectoryPoint(positions=[1.0])])
    )
    assert probe.spin_until(lambda: _reported(diagnostics, "['elbow'] not controlled here"), 3.0)
    matched(probe, states)
    states.publish(joint_state(6 * MS, ["rotor"], [0.3], [0.0]))
    assert probe.spin_until(lambda: len(commands) == 1)
    assert commands[0].data[0] == 0.0  # holding where it is


def test_joints_are_picked_by_name_and_the_state_topic_labels_its_values(probe: Probe) -> None:
    start(probe, mode="lockstep", joints=["a", "b"], law="pd", kd=0.0)
    states = probe.publisher(JointState, "/joint_states", common.PUBLISHER_QOS)
    goals = probe.publisher(
        JointTrajectory, "/fracpd_controller/joint_trajectory", common.PUBLISHER_QOS
    )
    commands = probe.listen(Float64MultiArray, COMMANDS)
    rows = probe.listen(Float64MultiArray, "/fracpd_controller/controller_state")
    matched(probe, goals)
    matched(probe, states)
    goals.publish(
        JointTrajectory(joint_names=["b", "a"], points=[JointTrajectoryPoint(positions=[2.0, 1.0])])
    )
    probe.spin_for(0.2)
    states.publish(joint_state(6 * MS, ["x", "b", "a"], [5.0, 0.0, 0.0], [0.0, 0.0, 0.0]))
    assert probe.spin_until(lambda: len(commands) == 1 and len(rows) == 1)
    # Friction compensation is 0 at rest: M = K_p e, per joint, in `joints` order.
    assert list(commands[0].data) == pytest.approx([0.25 * 1.0, 0.25 * 2.0])
    layout = rows[0].layout
    assert layout.dim[0].label == "a,b"
    assert layout.dim[1].label.split(",") == list(STATE_FIELDS)
    assert (layout.dim[0].size, layout.dim[1].size) == (2, len(STATE_FIELDS))
    assert (layout.dim[0].stride, layout.dim[1].stride) == (
        2 * len(STATE_FIELDS),
        len(STATE_FIELDS),
    )
    row_b = dict(zip(STATE_FIELDS, rows[0].data[len(STATE_FIELDS) :], strict=True))
    assert (row_b["position_ref"], row_b["error"], row_b["effort"]) == (2.0, 2.0, 0.5)
    assert row_b["trajectory_time"] == 0.0
    assert row_b["stamp"] == pytest.approx(0.006)
