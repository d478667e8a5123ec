"""``controller_node``: the fractional PD / PD^μ / PDD^{1/2} law between joint states and efforts.

Topics (see the README, "Running the loop in ROS 2"):

- subscribes ``/joint_states`` (sensor_msgs/JointState, best effort, keep-last 1)
  and ``~/joint_trajectory`` (trajectory_msgs/JointTrajectory, reliable, keep-last 1);
- publishes the effort command on ``/effort_controller/commands``
  (std_msgs/Float64MultiArray, values in ``joints`` order) or, with
  ``command_type: joint_state``, on ``/joint_commands`` (sensor_msgs/JointState,
  name + effort, stamped with the state it answers); ``~/controller_state``
  (std_msgs/Float64MultiArray, one row per joint, layout labels name joints and
  fields, see :mod:`fracpd_ros.loop.controller_state`); ``/diagnostics`` once a second.
  Publishers: reliable; the command keep-last 1 (common.COMMAND_QOS), the others
  keep-last 1000 (common.PUBLISHER_QOS).

Timing: in ``realtime`` a steady timer ticks every ``sample_time``; the sample
time is the tick's ROS time, and each joint's latest angle is carried to it with
its measured speed from its stamp (an age of about a millisecond at the default
1 kHz state rate, at most one sample), so the error samples are as evenly
spaced as the ticks, which the GL weights assume; missed periods are counted.
In ``lockstep`` each state message with a new stamp is one sample at that
stamp, a repeated stamp is answered with the cached command (filters
untouched), an older one is ignored.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Final

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.logging import get_logger
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout
from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg

from fracpd_ros import topics
from fracpd_ros.core import CoreError
from fracpd_ros.loop import controller_state
from fracpd_ros.loop.health import Health, Severity
from fracpd_ros.loop.joint_control import (
    NEVER_NS,
    ControllerBank,
    DeadlineMonitor,
    JointStateBuffer,
    checked_efforts,
)
from fracpd_ros.loop.parameters import (
    CONTROLLER_PARAMETERS,
    CommandType,
    ControllerSettings,
    Mode,
    controller_settings,
)
from fracpd_ros.loop.trajectory import JointTrajectory, TrajectoryFollower, TrajectoryPoint
from fracpd_ros.nodes import common

if TYPE_CHECKING:
    from rcl_interfaces.msg import SetParametersResult
    from rclpy.context import Context
    from rclpy.parameter import Parameter
    from rclpy.publisher import Publisher

    from fracpd_ros.aliases import BoolArray, FloatArray, IntArray
    from fracpd_ros.loop.joint_control import BankOutput
    from fracpd_ros.loop.trajectory import SetPointState

NODE_NAME: Final = topics.CONTROLLER_NODE
TRAJECTORY_TOPIC: Final = f"~/{topics.TRAJECTORY_NAME}"
STATE_TOPIC: Final = f"~/{topics.CONTROLLER_STATE_NAME}"

HEALTH: Final = {
    "rejected_states": Severity.WARN,
    "rejected_trajectories": Severity.WARN,
    "rejected_parameters": Severity.WARN,
    "rejected_updates": Severity.ERROR,
    "missed_deadlines": Severity.WARN,
    "saturated_samples": Severity.WARN,
    "samples": Severity.OK,
    "repeated_states": Severity.OK,
}


class ControllerNode(Node):
    """The controller of one or more joints (see the module notes and the README)."""

    def __init__(
        self, *, context: Context | None = None, parameter_overrides: list[Parameter] | None = None
    ) -> None:
        super().__init__(NODE_NAME, context=context, parameter_overrides=parameter_overrides)
        self._log = get_logger(self.get_name())
        self._settings = controller_settings(common.declare(self, CONTROLLER_PARAMETERS))
        settings = self._settings
        joints = settings.joints
        self._bank = ControllerBank(joints, settings.config)
        self._states = JointStateBuffer(joints)
        self._follower = TrajectoryFollower(joints)
        self._health = Health(HEALTH)
        self._deadlines = DeadlineMonitor(settings.config.sample_time_s)
        self._steady = common.steady_clock()
        self._last_stamp_ns = -1
        self._all_seen = False
        self._command: JointState | Float64MultiArray = (
            JointState(name=list(joints))
            if settings.command_type is CommandType.JOINT_STATE
            else Float64MultiArray()
        )
        self._commanded = False
        self._stale_joints: tuple[str, ...] = ()
        self._state_layout = MultiArrayLayout(
            dim=[
                MultiArrayDimension(label=d.label, size=d.size, stride=d.stride)
                for d in controller_state.layout(joints)
            ]
        )
        self._command_publisher: Publisher
        if settings.command_type is CommandType.JOINT_STATE:
            self._command_publisher = self.create_publisher(
                JointState, topics.STATE_COMMAND_TOPIC, common.COMMAND_QOS
            )
        else:
            self._command_publisher = self.create_publisher(
                Float64MultiArray, topics.ARRAY_COMMAND_TOPIC, common.COMMAND_QOS
            )
        self._state_publisher = self.create_publisher(
            Float64MultiArray, STATE_TOPIC, common.PUBLISHER_QOS
        )
        self._diagnostics_publisher = self.create_publisher(
            DiagnosticArray, topics.DIAGNOSTICS_TOPIC, common.PUBLISHER_QOS
        )
        self.create_subscription(
            JointState, topics.JOINT_STATES_TOPIC, self._on_joint_state, common.CONTROL_QOS
        )
        self.create_subscription(
            JointTrajectoryMsg, TRAJECTORY_TOPIC, self._on_trajectory, common.GOAL_QOS
        )
        if settings.mode is Mode.REALTIME:
            self.create_timer(settings.config.sample_time_s, self._on_tick, clock=self._steady)
        self.create_timer(common.DIAGNOSTICS_PERIOD_S, self._on_diagnostics, clock=self._steady)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self._log.info(
            f"ready: {settings.config.gains.law.value} on {', '.join(joints)}, "
            f"{settings.mode.value}, Ts = {settings.config.sample_time_s:g} s"
        )

    # --- inputs -------------------------------------------------------------------------

    def _reject(self, counter: str, exc: CoreError) -> None:
        self._health.count(counter, str(exc))
        self._log.warning(
            f"{counter.replace('_', ' ')}: {exc}", throttle_duration_sec=common.LOG_THROTTLE_S
        )

    def _on_joint_state(self, msg: JointState) -> None:
        received = self.get_clock().now().nanoseconds
        stamp = common.stamp_ns(msg.header.stamp)
        try:
            updated = self._states.update(msg.name, msg.position, msg.velocity, stamp, received)
        except CoreError as exc:
            self._reject("rejected_states", exc)
            return
        if self._settings.mode is not Mode.LOCKSTEP or not updated:
            return
        if len(updated) != len(self._settings.joints):
            self._reject(
                "rejected_states",
                CoreError(f"joint state: lockstep needs {list(self._settings.joints)} together"),
            )
        elif stamp == self._last_stamp_ns:
            # A re-published sample: answer it again, do not filter it twice.
            self._health.count("repeated_states")
            if self._commanded:
                self._command_publisher.publish(self._command)
        elif stamp > self._last_stamp_ns:
            self._last_stamp_ns = stamp
            self._count_missed(self._deadlines.tick(stamp))
            self._control(received, self._states.stamp_ns, self._states.position)

    def _on_trajectory(self, msg: JointTrajectoryMsg) -> None:
        try:
            trajectory = JointTrajectory(
                tuple(msg.joint_names),
                tuple(
                    TrajectoryPoint(
                        common.stamp_ns(p.time_from_start) / common.NS_PER_S,
                        tuple(p.positions),
                        tuple(p.velocities),
                        tuple(p.accelerations),
                        tuple(p.effort),
                    )
                    for p in msg.points
                ),
            )
            self._follower.submit(trajectory, common.stamp_ns(msg.header.stamp))
        except CoreError as exc:
            self._reject("rejected_trajectories", exc)
            return
        self._log.info(f"trajectory of {len(msg.points)} points ({trajectory.interpolation.value})")

    def _on_tick(self) -> None:
        self._count_missed(self._deadlines.tick(self._steady.now().nanoseconds))
        now = self.get_clock().now().nanoseconds
        times = np.full(len(self._settings.joints), now, dtype=np.int64)
        position = self._states.extrapolated_position(now, self._settings.config.sample_time_s)
        self._control(now, times, position)

    def _count_missed(self, missed: int) -> None:
        if missed:
            self._health.count("missed_deadlines", amount=missed)

    # --- the sample ---------------------------------------------------------------------

    def _control(self, now_ns: int, sample_ns: IntArray, position: FloatArray) -> None:
        states = self._states
        fresh = states.fresh(now_ns, self._settings.state_timeout_s)
        self._watch(fresh)
        setpoint: SetPointState | None = None
        reference = (np.zeros(fresh.size), np.zeros(fresh.size))
        try:
            if self._all_seen or np.all(states.received_ns > NEVER_NS):
                self._all_seen = True
                setpoint = self._follower.sample(sample_ns, position)
                reference = (setpoint.position, setpoint.velocity)
            else:
                # Until every joint has reported, there is no position to hold: all idle.
                fresh[:] = False
            output = self._bank.update(*reference, position, states.velocity, fresh)
            efforts = checked_efforts(output.efforts, self._settings.config.effort_limit)
        except CoreError as exc:
            self._reject("rejected_updates", exc)
            return
        self._publish_command(efforts, int(sample_ns.max()))
        self._publish_state(sample_ns, position, setpoint, output)

    def _watch(self, fresh: BoolArray) -> None:
        if not self._stale_joints and fresh.all():
            return  # the common case, checked without building a tuple
        stale = tuple(j for j, ok in zip(self._settings.joints, fresh, strict=True) if not ok)
        if stale == self._stale_joints:
            return
        timeout = self._settings.state_timeout_s
        if stale:
            text = f"no joint state within {timeout:g} s for {', '.join(stale)}: zero effort"
            self._health.condition("watchdog", Severity.ERROR, text)
            if np.any(self._states.received_ns > NEVER_NS):
                self._log.error(text)
            else:  # start-up: an error on /diagnostics, but nothing has failed yet
                self._log.info(f"waiting for the first joint state of {', '.join(stale)}")
        else:
            self._log.info("joint states in: controlling")
            self._health.condition("watchdog", Severity.ERROR)
        self._stale_joints = stale

    def _publish_command(self, efforts: tuple[float, ...], stamp_ns: int) -> None:
        # One message object, refilled: publish() serialises it at once, and the
        # object then holds the last command, to repeat for a re-published state.
        message = self._command
        if isinstance(message, JointState):
            message.effort = efforts
            message.header.stamp = common.stamp_msg(stamp_ns)
        else:
            message.data = efforts
        self._command_publisher.publish(message)
        self._commanded = True

    def _publish_state(
        self,
        sample_ns: IntArray,
        position: FloatArray,
        setpoint: SetPointState | None,
        output: BankOutput,
    ) -> None:
        self._health.count("samples")
        self._health.count("saturated_samples", amount=sum(o.saturated for o in output.outputs))
        if not self._state_publisher.get_subscription_count():
            return  # nobody listens: spare the row building (the loop's critical path)
        rows = controller_state.state_rows(
            sample_ns,
            position,
            self._states.velocity,
            setpoint,
            output,
            sample=self._health.totals["samples"],
            missed_deadlines=self._deadlines.missed,
        )
        self._state_publisher.publish(Float64MultiArray(layout=self._state_layout, data=rows))

    # --- parameters and diagnostics ------------------------------------------------------

    def _on_set_parameters(self, changes: list[Parameter]) -> SetParametersResult:
        result = common.validate_set(self, CONTROLLER_PARAMETERS, controller_settings, changes)
        if not result.successful:
            self._health.count("rejected_parameters", result.reason)
            self._log.warning(f"parameters rejected: {result.reason}")
        return result

    def _on_parameters_set(self, _changes: list[Parameter]) -> None:
        settings: ControllerSettings = controller_settings(
            common.current_values(self, CONTROLLER_PARAMETERS)
        )
        self._bank.reconfigure(settings.config, transfer_samples=settings.transfer_samples)
        self._settings = settings
        gains = settings.config.gains
        self._log.info(
            f"retuned: {gains.law.value} kp={gains.kp:g} kd={gains.kd:g} khd={gains.khd:g} "
            f"kfd={gains.kfd:g} mu={gains.mu:g} (offset faded over "
            f"{settings.transfer_samples} samples)"
        )

    def _on_diagnostics(self) -> None:
        report = self._health.report()
        self._diagnostics_publisher.publish(common.diagnostics(self, NODE_NAME, report))


def main(args: list[str] | None = None) -> int:
    """Run ``controller_node`` until SIGINT/SIGTERM; 0 on a clean stop, 1 on bad parameters."""
    return common.run("controller_node", ControllerNode, args)


if __name__ == "__main__":
    sys.exit(main())
