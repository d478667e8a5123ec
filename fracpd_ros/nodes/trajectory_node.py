"""``trajectory_node``: sends the paper's trapezoidal speed law (or a step) to the controller.

Publishes one ``trajectory_msgs/JointTrajectory`` on
``/fracpd_controller/joint_trajectory`` (reliable, keep-last 1000) as soon as
``min_subscribers`` subscriptions are matched (default 1; 2 with a recorder),
then idles until stopped. The trapezoid (α, t_fin, θ_r;
defaults 0.2, 1 s, 80 rad) is sent as cubic-Hermite points at its breakpoints,
which the controller's interpolation reproduces exactly
(:func:`fracpd_ros.loop.trajectory.profile_trajectory`); a step is one point.
With ``start_delay`` 0 the stamp is zero: the motion starts at the
controller's first sample after receipt; otherwise it starts ``start_delay``
seconds after publication (node clock: sim time under ``use_sim_time``).
With ``exit_after_send`` it exits with status 0 once the subscriber has
acknowledged the trajectory (it logs an error and idles if that takes over 10 s).
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Final

from builtin_interfaces.msg import Duration
from rclpy.duration import Duration as RosDuration
from rclpy.logging import get_logger
from rclpy.node import Node
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from fracpd_ros import topics
from fracpd_ros.loop.parameters import TRAJECTORY_PARAMETERS, trajectory_settings
from fracpd_ros.loop.trajectory import profile_trajectory
from fracpd_ros.nodes import common

if TYPE_CHECKING:
    from rclpy.context import Context
    from rclpy.parameter import Parameter

NODE_NAME: Final = topics.TRAJECTORY_NODE
MATCH_POLL_S: Final = 0.02
ACK_TIMEOUT_S: Final = 10.0


def _duration(seconds: float) -> Duration:
    sec, nanosec = divmod(round(seconds * common.NS_PER_S), common.NS_PER_S)
    return Duration(sec=sec, nanosec=nanosec)


class TrajectoryNode(Node):
    """Publishes one set-point trajectory (see the module notes)."""

    def __init__(
        self, *, context: Context | None = None, parameter_overrides: list[Parameter] | None = None
    ) -> None:
        super().__init__(NODE_NAME, context=context, parameter_overrides=parameter_overrides)
        self._log = get_logger(self.get_name())
        self._settings = trajectory_settings(common.declare(self, TRAJECTORY_PARAMETERS))
        self._publisher = self.create_publisher(
            JointTrajectory, topics.TRAJECTORY_TOPIC, common.PUBLISHER_QOS
        )
        self._sent = False
        self.finished = False
        """Set once the trajectory is acknowledged, with ``exit_after_send``."""
        self._timer = self.create_timer(MATCH_POLL_S, self._on_poll, clock=common.steady_clock())
        self._log.info(f"ready: waiting for a subscriber on {self._publisher.topic_name}")

    def _on_poll(self) -> None:
        # A recorder may match first: wait until the controller can be among them.
        if self._sent or self._publisher.get_subscription_count() < self._settings.min_subscribers:
            return
        settings = self._settings
        trajectory = profile_trajectory(settings.setpoint, settings.joints)
        message = JointTrajectory(joint_names=list(trajectory.joint_names))
        if settings.start_delay_s > 0.0:
            start = self.get_clock().now().nanoseconds + round(
                settings.start_delay_s * common.NS_PER_S
            )
            message.header.stamp = common.stamp_msg(start)
        message.points = [
            JointTrajectoryPoint(
                positions=list(point.positions),
                velocities=list(point.velocities),
                time_from_start=_duration(point.time_from_start_s),
            )
            for point in trajectory.points
        ]
        self._publisher.publish(message)
        self._sent = True
        self._timer.cancel()
        self._log.info(
            f"sent {type(settings.setpoint).__name__} as {len(message.points)} points to "
            f"{', '.join(settings.joints)}"
        )
        if not settings.exit_after_send:
            return
        if self._publisher.wait_for_all_acked(RosDuration(seconds=ACK_TIMEOUT_S)):
            self._log.info("acknowledged by every subscriber: exiting")
            self.finished = True
        else:
            self._log.error(f"trajectory not acknowledged within {ACK_TIMEOUT_S:g} s; idling")


def main(args: list[str] | None = None) -> int:
    """Run ``trajectory_node`` until a signal (or sent, with ``exit_after_send``); 0, or 1."""
    return common.run("trajectory_node", TrajectoryNode, args)


if __name__ == "__main__":
    sys.exit(main())
