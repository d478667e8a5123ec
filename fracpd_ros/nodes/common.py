"""ROS plumbing shared by the nodes: QoS, parameter declaration, stamps, diagnostics, main loop."""

from __future__ import annotations

import signal
import sys
import time
from typing import TYPE_CHECKING, Final, Protocol, runtime_checkable

import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.logging import get_logger
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import try_shutdown

from fracpd_ros.core import CoreError

if TYPE_CHECKING:
    from collections.abc import Callable, Mapping
    from types import FrameType

    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from fracpd_ros.aliases import ParameterValue
    from fracpd_ros.loop.health import HealthReport
    from fracpd_ros.loop.parameters import ParameterSpec

NS_PER_S: Final = 1_000_000_000

LOG_THROTTLE_S: Final = 1.0
"""Shortest interval between two log lines about the same kind of rejected input, s."""


def _keep_last(depth: int, reliability: ReliabilityPolicy) -> QoSProfile:
    """A volatile keep-last profile (every profile of the package is one)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=reliability,
        durability=DurabilityPolicy.VOLATILE,
    )


PUBLISHER_HISTORY_DEPTH: Final = 1000
"""Samples a publisher keeps for re-sending to a reliable reader that fell behind."""
PUBLISHER_QOS: Final = _keep_last(PUBLISHER_HISTORY_DEPTH, ReliabilityPolicy.RELIABLE)
"""Publishers of states, diagnostics, /clock and trajectories: reliable, keep-last 1000.

A reliable reader (a recorder) that stalls gets every sample re-sent
from this history once it runs again, as long as it is fewer than 1000 behind
(6 s of controller states at Ts = 6 ms, under 1 s of wall time in lockstep;
1 s of 1 kHz joint states); with keep-last 1, a recorder stopped for a moment
got 8 of 500 samples. Keep-last never blocks the publisher, and best-effort
subscriptions still take only the newest.
"""
COMMAND_QOS: Final = _keep_last(1, ReliabilityPolicy.RELIABLE)
"""Effort command publishers: reliable, keep-last 1 (the newest command wins).

A deeper history would replay stale efforts to a reliable subscriber (e.g. a
ros2_control stack) that stalled, and on a lossy link hold newer commands back
while older ones are re-sent. Every command is also in ``~/controller_state``.
"""
CONTROL_QOS: Final = _keep_last(1, ReliabilityPolicy.BEST_EFFORT)
"""Control-path subscriptions (joint states, effort commands): best effort, keep-last 1."""
GOAL_QOS: Final = COMMAND_QOS
"""Trajectory subscription: reliable keep-last 1 (a goal is sent once; the newest wins)."""

DIAGNOSTICS_PERIOD_S: Final = 1.0
UNCONVERTIBLE: Final = "Unable to convert call argument"
"""pybind11's message when rclpy's take cannot convert a received sample."""
STEADY: Final = ClockType.STEADY_TIME


def steady_clock() -> Clock:
    """A monotonic clock for timers that must run whatever ROS time does (e.g. before /clock)."""
    return Clock(clock_type=STEADY)


def declare(node: Node, specs: tuple[ParameterSpec, ...]) -> dict[str, ParameterValue]:
    """Declare ``specs`` on ``node`` with descriptors; the values in force (overrides applied)."""
    for spec in specs:
        descriptor = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
        if spec.low is not None and spec.high is not None:
            if isinstance(spec.default, int) and not isinstance(spec.default, bool):
                descriptor.integer_range = [
                    IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)
                ]
            else:
                descriptor.floating_point_range = [
                    FloatingPointRange(from_value=spec.low, to_value=spec.high, step=0.0)
                ]
        default = list(spec.default) if isinstance(spec.default, tuple) else spec.default
        node.declare_parameter(spec.name, default, descriptor)
    return current_values(node, specs)


def current_values(
    node: Node, specs: tuple[ParameterSpec, ...], changes: list[Parameter] | None = None
) -> dict[str, ParameterValue]:
    """The node's values of ``specs``, with ``changes`` (a pending set) applied on top."""
    values: dict[str, ParameterValue] = {
        spec.name: _plain(node.get_parameter(spec.name).value) for spec in specs
    }
    for parameter in changes or ():
        values[parameter.name] = _plain(parameter.value)
    return values


def _plain(value: object) -> ParameterValue:
    if isinstance(value, bool | int | float | str):
        return value
    return tuple(str(v) for v in value)  # type: ignore[attr-defined]  # string arrays


def validate_set(
    node: Node,
    specs: tuple[ParameterSpec, ...],
    validate: Callable[[Mapping[str, ParameterValue]], object],
    changes: list[Parameter],
) -> SetParametersResult:
    """On-set callback body: judge the whole set the change would leave; reject with the reason."""
    try:
        validate(current_values(node, specs, changes))
    except CoreError as exc:
        return SetParametersResult(successful=False, reason=str(exc))
    return SetParametersResult(successful=True)


def stamp_ns(stamp: Time) -> int:
    """A ``builtin_interfaces/Time`` as integer nanoseconds."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def stamp_msg(nanoseconds: int) -> Time:
    """Integer nanoseconds as a ``builtin_interfaces/Time``."""
    sec, nanosec = divmod(nanoseconds, NS_PER_S)
    return Time(sec=sec, nanosec=nanosec)


def diagnostics(node: Node, hardware_id: str, report: HealthReport) -> DiagnosticArray:
    """A one-status ``/diagnostics`` message named after the node."""
    status = DiagnosticStatus(
        level=bytes([int(report.level)]),
        name=f"{node.get_name()}: loop",
        message=report.message,
        hardware_id=hardware_id,
        values=[KeyValue(key=k, value=v) for k, v in report.values],
    )
    message = DiagnosticArray(status=[status])
    message.header.stamp = node.get_clock().now().to_msg()
    return message


@runtime_checkable
class Finishing(Protocol):
    """A node that can be done with its job (then :func:`run` returns)."""

    @property
    def finished(self) -> bool:
        """Whether the job is done."""
        ...


STOP_SIGNALS: Final = (signal.SIGINT, signal.SIGTERM)
SIGNAL_POLL_S: Final = 0.1
"""Longest wait before a node sees SIGINT/SIGTERM, s (its wake-up timer's period)."""


class StopRequest:
    """SIGINT and SIGTERM as a flag that the spin loop polls.

    rclpy's own handlers shut the context down from a separate thread while a
    callback or ``destroy_node`` may be running on the main one, and chain to
    Python's ``KeyboardInterrupt``. With them, of 200 node processes stopped by
    a signal, 2 hung in ``destroy_node`` and 2 printed a ``KeyboardInterrupt``
    raised inside an rclpy ``__del__``; with this, none of over 500. The Python
    handler only records the signal, and the main thread stops on its own, in
    order.
    """

    def __init__(self) -> None:
        self.signal: signal.Signals | None = None
        for signum in STOP_SIGNALS:
            signal.signal(signum, self._on_signal)

    def _on_signal(self, signum: int, _frame: FrameType | None) -> None:
        # A repeated signal changes nothing: a launcher's SIGINT often follows the
        # terminal's Ctrl-C to the whole process group, and must not cut the stop short.
        self.signal = signal.Signals(signum)

    @property
    def requested(self) -> bool:
        """Whether a stop signal has arrived."""
        return self.signal is not None

    def ignore_from_now(self) -> None:
        """Ignore SIGINT and SIGTERM: the process is done and exiting.

        Python's finalisation puts the default action (terminate) back for
        signals with a Python handler, so a launcher's SIGINT arriving then
        would end a clean exit with status -2; an ignored signal stays ignored.
        """
        for signum in STOP_SIGNALS:
            signal.signal(signum, signal.SIG_IGN)


def init(args: list[str] | None) -> StopRequest:
    """``rclpy.init`` without rclpy's signal handlers; the stop request that replaces them."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    return StopRequest()


def spin(node: Node, stop: StopRequest, *, drain: Callable[[], int] | None = None) -> None:
    """Spin ``node`` until ``stop`` is requested, the context is shut down, or its job is done.

    A steady-clock timer wakes the executor every :data:`SIGNAL_POLL_S`, so that
    the Python signal handler runs even when nothing else is due (Python runs
    handlers only between bytecodes, not inside ``rcl_wait``); a signal is seen
    once the running callback returns. With ``drain`` (a count of the messages
    handled so far), a stop (signal or job done) first takes what the
    subscriptions still hold (see :func:`_drain`). The caller destroys the node.
    """
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    wake = node.create_timer(SIGNAL_POLL_S, lambda: None, clock=steady_clock())
    log = get_logger(node.get_name())
    job = node if isinstance(node, Finishing) else None
    try:
        while not stop.requested and not (job is not None and job.finished):
            try:
                executor.spin_once()
            except RuntimeError as exc:
                if not executor.context.ok():
                    return  # shut down by someone else (rclpy raises RCLError then)
                # rclpy raises this when a received sample does not convert to a
                # Python message (e.g. a string that is not UTF-8): drop it, go on.
                if UNCONVERTIBLE not in str(exc):
                    raise
                # rclpy's logger takes one message string (no %-args, no traceback).
                log.error(f"dropped a message rclpy could not convert: {exc}")  # noqa: G004, TRY400
        if drain is not None and executor.context.ok():
            _drain(executor, drain)
    except ExternalShutdownException:
        pass  # the context was shut down by someone else: the same clean stop
    finally:
        node.destroy_timer(wake)
        executor.remove_node(node)
        executor.shutdown()


DRAIN_IDLE_S: Final = 0.05
DRAIN_LIMIT_S: Final = 3.0


def _drain(executor: SingleThreadedExecutor, handled: Callable[[], int]) -> None:
    """Take received messages until none arrives for DRAIN_IDLE_S (at most DRAIN_LIMIT_S).

    What DDS has delivered but the node has not yet taken when the stop comes
    would otherwise be lost (a recorder behind under load). A source that keeps
    publishing is cut off after DRAIN_LIMIT_S.
    """
    deadline = time.monotonic() + DRAIN_LIMIT_S
    count, idle_since = handled(), time.monotonic()
    while (now := time.monotonic()) < deadline and now - idle_since < DRAIN_IDLE_S:
        executor.spin_once(timeout_sec=DRAIN_IDLE_S)
        if (latest := handled()) != count:
            count, idle_since = latest, time.monotonic()


def run(name: str, factory: Callable[[], Node], args: list[str] | None) -> int:
    """Create and spin one node until SIGINT/SIGTERM (or it is :class:`Finishing`); the status.

    Start-up errors (invalid parameters) are printed as one line and give 1;
    a signal ends the spin (see :class:`StopRequest`) and gives 0, without a
    traceback.
    """
    stop = init(args)
    try:
        node = factory()
    except (CoreError, ParameterException, ValueError) as exc:
        sys.stderr.write(f"{name}: {exc}\n")
        try_shutdown()
        return 1
    try:
        spin(node, stop)
    finally:
        node.destroy_node()
        try_shutdown()
        stop.ignore_from_now()
    return 0
