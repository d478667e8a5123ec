"""``rotor_sim_node``: the paper's rotor (J = 1.04e-3 kg·m², K_f = 1.45e-3 N·m·s/rad) as a drive.

Topics (see the README, "Running the loop in ROS 2"):

- subscribes the effort command in both forms, best effort, keep-last 1:
  ``/effort_controller/commands`` (std_msgs/Float64MultiArray, one value per
  joint in ``joints`` order) and ``/joint_commands`` (sensor_msgs/JointState,
  name + effort; other joints' names are ignored);
- publishes ``/joint_states`` (sensor_msgs/JointState: position, velocity and
  the applied effort of each joint, stamped), ``/clock`` in lockstep, and
  ``/diagnostics`` once a second; reliable, keep-last 1000 (common.PUBLISHER_QOS).

``realtime``: the rotor is integrated exactly over the wall time between events
(every command's arrival, every state publication at ``state_rate``), and a
joint whose last command is older than ``command_timeout`` gets zero torque, as
a drive does. ``lockstep``: the state of sample k is published stamped with
sim time k·Ts, then ``/clock`` (the controller answers the state by its stamp,
which keeps the clock off the critical path); the rotor advances one Ts only
when the command for sample k has arrived (stamped: equal stamp;
Float64MultiArray: counted, see :mod:`fracpd_ros.loop.lockstep`), and the
state is re-published after ``resend_timeout`` (wall) without one. ``/clock``
goes out with every sample, or once per ``clock_period`` of sim time.
"""

from __future__ import annotations

import math
import sys
from typing import TYPE_CHECKING, Final

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.logging import get_logger
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from fracpd_ros import topics
from fracpd_ros.core import CoreError, RotorState
from fracpd_ros.loop.health import Health, Severity
from fracpd_ros.loop.lockstep import LockstepGate
from fracpd_ros.loop.parameters import SIMULATOR_PARAMETERS, Mode, simulator_settings
from fracpd_ros.loop.rotor_sim import RotorSimulator
from fracpd_ros.nodes import common

if TYPE_CHECKING:
    from collections.abc import Sequence

    from rcl_interfaces.msg import SetParametersResult
    from rclpy.context import Context
    from rclpy.parameter import Parameter

NODE_NAME: Final = topics.SIMULATOR_NODE
RESEND_CHECKS: Final = 2
"""Resend-timer ticks per ``resend_timeout``."""

HEALTH: Final = {
    "rejected_commands": Severity.WARN,
    "command_timeouts": Severity.WARN,
    "resent_states": Severity.OK,
    "samples": Severity.OK,
}


class RotorSimNode(Node):
    """One simulated rotor per joint (see the module notes and the README)."""

    def __init__(
        self, *, context: Context | None = None, parameter_overrides: list[Parameter] | None = None
    ) -> None:
        super().__init__(NODE_NAME, context=context, parameter_overrides=parameter_overrides)
        self._log = get_logger(self.get_name())
        settings = simulator_settings(common.declare(self, SIMULATOR_PARAMETERS))
        self._settings = settings
        self._joints = settings.joints
        self._index = {name: i for i, name in enumerate(self._joints)}
        start = RotorState(settings.initial_position_rad, 0.0)
        self._rotors = [RotorSimulator(settings.model, start) for _ in self._joints]
        self._health = Health(HEALTH)
        self._steady = common.steady_clock()
        self._state_publisher = self.create_publisher(
            JointState, topics.JOINT_STATES_TOPIC, common.PUBLISHER_QOS
        )
        self._diagnostics_publisher = self.create_publisher(
            DiagnosticArray, topics.DIAGNOSTICS_TOPIC, common.PUBLISHER_QOS
        )
        self.create_subscription(
            Float64MultiArray,
            topics.ARRAY_COMMAND_TOPIC,
            self._on_array_command,
            common.CONTROL_QOS,
        )
        self.create_subscription(
            JointState, topics.STATE_COMMAND_TOPIC, self._on_state_command, common.CONTROL_QOS
        )
        self.create_timer(common.DIAGNOSTICS_PERIOD_S, self._on_diagnostics, clock=self._steady)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self._lockstep = settings.mode is Mode.LOCKSTEP
        self._gate = LockstepGate(
            settings.sample_time_s, settings.resend_timeout_s, settings.clock_period_s
        )
        if self._lockstep:
            self._clock_publisher = self.create_publisher(
                Clock, topics.CLOCK_TOPIC, common.PUBLISHER_QOS
            )
            self.create_timer(
                settings.resend_timeout_s / RESEND_CHECKS, self._on_resend_check, clock=self._steady
            )
            self._publish_sample()
        else:
            self._time_ns = self.get_clock().now().nanoseconds
            self._command_received_ns = [self._time_ns] * len(self._joints)
            self._timed_out = [False] * len(self._joints)
            self.create_timer(settings.state_period_s, self._on_state_timer)
        self._log.info(
            f"ready: {len(self._joints)} rotor(s) {', '.join(self._joints)}, "
            f"{settings.mode.value}, J = {settings.model.rotor.inertia_kgm2:g} kg·m²"
        )

    # --- commands -----------------------------------------------------------------------

    def _reject(self, reason: str) -> None:
        self._health.count("rejected_commands", reason)
        self._log.warning(
            f"command rejected: {reason}", throttle_duration_sec=common.LOG_THROTTLE_S
        )

    def _on_array_command(self, msg: Float64MultiArray) -> None:
        efforts = tuple(msg.data)
        if len(efforts) != len(self._joints):
            self._reject(f"{len(efforts)} efforts for joints {list(self._joints)}")
            return
        if not all(math.isfinite(e) for e in efforts):
            self._reject(f"efforts {list(efforts)} must be finite")
            return
        if self._lockstep:
            self._step(efforts)  # counted: the answer to the sample just published
        else:
            self._command(range(len(efforts)), efforts)

    def _on_state_command(self, msg: JointState) -> None:
        if len(msg.effort) != len(msg.name):
            self._reject(f"{len(msg.name)} names but {len(msg.effort)} efforts")
            return
        pairs = [
            (self._index[n], e)
            for n, e in zip(msg.name, msg.effort, strict=True)
            if n in self._index
        ]
        if not all(math.isfinite(e) for _, e in pairs):
            self._reject(f"efforts {list(msg.effort)} must be finite")
            return
        if not self._lockstep:
            self._command([i for i, _ in pairs], [e for _, e in pairs])
            return
        if len({i for i, _ in pairs}) != len(self._joints):
            self._reject(f"lockstep needs an effort for each of {list(self._joints)}")
            return
        if self._gate.accepts_stamped(common.stamp_ns(msg.header.stamp)):
            efforts = [0.0] * len(self._joints)
            for i, effort in pairs:
                efforts[i] = effort
            self._step(tuple(efforts))

    # --- real time ----------------------------------------------------------------------

    def _advance_to(self, now_ns: int) -> None:
        if now_ns > self._time_ns:
            duration_s = (now_ns - self._time_ns) / common.NS_PER_S
            for rotor in self._rotors:
                rotor.advance(duration_s)
            self._time_ns = now_ns

    def _command(self, joints: Sequence[int], efforts: Sequence[float]) -> None:
        now = self.get_clock().now().nanoseconds
        self._advance_to(now)
        for i, effort in zip(joints, efforts, strict=True):
            self._rotors[i].apply(effort)
            self._command_received_ns[i] = now
            self._timed_out[i] = False

    def _on_state_timer(self) -> None:
        now = self.get_clock().now().nanoseconds
        self._advance_to(now)
        timeout_ns = round(self._settings.command_timeout_s * common.NS_PER_S)
        for i, rotor in enumerate(self._rotors):
            if not self._timed_out[i] and now - self._command_received_ns[i] > timeout_ns:
                self._timed_out[i] = True
                rotor.apply(0.0)
                self._health.count("command_timeouts", self._joints[i])
        waiting = [j for j, out in zip(self._joints, self._timed_out, strict=True) if out]
        self._health.condition(
            "timeout",
            Severity.WARN,
            f"no command within {self._settings.command_timeout_s:g} s for "
            f"{', '.join(waiting)}: zero torque"
            if waiting
            else "",
        )
        self._publish_state(now)

    # --- lockstep -----------------------------------------------------------------------

    def _step(self, efforts: tuple[float, ...]) -> None:
        try:
            for rotor, effort in zip(self._rotors, efforts, strict=True):
                rotor.apply(effort)
                rotor.advance(self._settings.sample_time_s)
        except CoreError as exc:
            self._reject(str(exc))
            return
        self._gate.advance()
        self._publish_sample()

    def _publish_sample(self) -> None:
        gate = self._gate
        # The state first: the controller answers it without waiting for the
        # clock (it uses the stamp), which keeps /clock off the critical path.
        self._publish_state(gate.stamp_ns)
        if gate.clock_due():
            self._clock_publisher.publish(Clock(clock=common.stamp_msg(gate.stamp_ns)))
        gate.published(self._steady_s())

    def _on_resend_check(self) -> None:
        gate = self._gate
        now = self._steady_s()
        if gate.resend_due(now):
            gate.resent(now)
            self._health.count("resent_states")
            self._publish_state(gate.stamp_ns)
            self._clock_publisher.publish(Clock(clock=common.stamp_msg(gate.stamp_ns)))

    def _steady_s(self) -> float:
        return self._steady.now().nanoseconds / common.NS_PER_S

    # --- shared -------------------------------------------------------------------------

    def _publish_state(self, stamp_ns: int) -> None:
        measured = [rotor.measure() for rotor in self._rotors]
        message = JointState(
            name=list(self._joints),
            position=[m.position for m in measured],
            velocity=[m.velocity for m in measured],
            effort=[rotor.torque_nm for rotor in self._rotors],
        )
        message.header.stamp = common.stamp_msg(stamp_ns)
        self._state_publisher.publish(message)
        self._health.count("samples")

    def _on_set_parameters(self, changes: list[Parameter]) -> SetParametersResult:
        return common.validate_set(self, SIMULATOR_PARAMETERS, simulator_settings, changes)

    def _on_parameters_set(self, _changes: list[Parameter]) -> None:
        self._settings = simulator_settings(common.current_values(self, SIMULATOR_PARAMETERS))
        for rotor in self._rotors:
            rotor.reconfigure(self._settings.model)
        self._log.info("model parameters changed")

    def _on_diagnostics(self) -> None:
        report = self._health.report()
        self._diagnostics_publisher.publish(common.diagnostics(self, NODE_NAME, report))


def main(args: list[str] | None = None) -> int:
    """Run ``rotor_sim_node`` until SIGINT/SIGTERM; 0 on a clean stop, 1 on bad parameters."""
    return common.run("rotor_sim_node", RotorSimNode, args)


if __name__ == "__main__":
    sys.exit(main())
