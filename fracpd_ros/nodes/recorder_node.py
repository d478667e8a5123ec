"""``recorder_node``: records topics into a rosbag2 bag (MCAP by default) with ``rosbags``.

Subscriptions are raw: the CDR bytes are written as received, stamped with the
node clock on receipt (sim time under ``use_sim_time``). The graph is polled
every ``discovery_interval`` s, so topics that appear later are recorded too;
each requested topic is subscribed, with its type from the graph, as soon as

- it has publishers: QoS adapted to them as rosbag2 does (reliable if every
  publisher is, else best effort; transient local if every publisher is);
- or it has only subscribers, all reliable: reliable, volatile, so that a
  message published once when its publisher starts (a trajectory) is caught.

History keep-last ``queue_depth``. A topic enters the bag with its first
message, with the offered QoS profiles and RIHS01 hash of its publishers then.

The bag's metadata ``custom_data`` names the run: ``fracpd.parameters`` (JSON
``{node: {parameter: value}}`` of each node in ``parameter_nodes``, fetched
through its parameter services as soon as they answer) and
``fracpd.parameter_changes`` (JSON list of ``[receive time ns, node, name,
value]`` from ``/parameter_events`` during the recording: changes and deletions, not
the declarations of a node starting up); see :mod:`fracpd_ros.bag.custom_data`.

With ``duration`` > 0 the recorder stops by itself ``duration`` seconds of node
time (sim time under ``use_sim_time``) after the first message on
``duration_from`` (or, without it, after it started: at its first ``/clock``
under sim time), takes what its subscriptions still hold (until they are quiet
for 50 ms, at most 3 s: stop the publishers once it has finished), closes the
bag and exits 0. It prints ``started`` and ``finished <wall time of the span,
s>`` on stdout at the two ends of that span, so a launcher can time the run.
"""

from __future__ import annotations

import functools
import importlib
import json
import math
import sys
import time
from typing import TYPE_CHECKING, Any, Final

from rcl_interfaces.msg import ParameterDescriptor, ParameterEvent
from rcl_interfaces.srv import GetParameters, ListParameters
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.exceptions import ParameterException
from rclpy.logging import get_logger
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_parameter_events,
)
from rclpy.utilities import try_shutdown
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

from fracpd_ros import topics
from fracpd_ros.bag import FLUSH_INTERVAL_S, BagError, BagWriter, StorageFormat
from fracpd_ros.bag.custom_data import PARAMETER_CHANGES_KEY, PARAMETERS_KEY
from fracpd_ros.bag.writer import check_topic_type
from fracpd_ros.nodes import common

if TYPE_CHECKING:
    from collections.abc import Sequence

    from rclpy.duration import Duration
    from rclpy.subscription import Subscription
    from rclpy.task import Future
    from rclpy.topic_endpoint_info import TopicEndpointInfo

NODE_NAME: Final = topics.RECORDER_NODE
CLOCK_TOPIC: Final = topics.CLOCK_TOPIC
DEFAULT_QUEUE_DEPTH: Final = 10000
DEFAULT_DISCOVERY_INTERVAL_S: Final = 0.1
FLUSH_TIMER_FRACTION: Final = 0.1
"""The flush timer runs every ``flush_interval``·0.1: a message is flushed within 1.1 intervals."""

PARAMETER_NODES: Final = tuple(
    topics.node_path(name) for name in (topics.CONTROLLER_NODE, topics.TRAJECTORY_NODE)
)


def _qos_time(duration: Duration) -> QosTime:
    seconds, nanoseconds = divmod(duration.nanoseconds, 1_000_000_000)
    return QosTime(seconds, nanoseconds)


def bag_qos(profile: QoSProfile) -> Qos:
    """A publisher's QoS profile in the form rosbag2 stores (``offered_qos_profiles``)."""
    return Qos(
        history=QosHistory(int(profile.history)),
        depth=profile.depth,
        reliability=QosReliability(int(profile.reliability)),
        durability=QosDurability(int(profile.durability)),
        deadline=_qos_time(profile.deadline),
        lifespan=_qos_time(profile.lifespan),
        liveliness=QosLiveliness(int(profile.liveliness)),
        liveliness_lease_duration=_qos_time(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions,
    )


def subscription_qos(publishers: Sequence[TopicEndpointInfo], depth: int) -> QoSProfile:
    """Request compatible with every publisher, as rosbag2's ``adapt_request_to_offers``."""
    profiles = [p.qos_profile for p in publishers]
    reliable = all(p.reliability == ReliabilityPolicy.RELIABLE for p in profiles)
    latched = all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def message_class(msgtype: str) -> Any:  # noqa: ANN401 - rosidl message classes are untyped
    """The Python class of ``pkg/msg/Type``.

    Raises
    ------
    BagError
        The type is malformed or its package is not installed.

    """
    package, _, name = msgtype.rpartition("/")
    try:
        return getattr(importlib.import_module(package.replace("/", ".")), name)
    except (ImportError, AttributeError, ValueError) as exc:
        msg = f"type {msgtype!r}: no Python message class ({exc})"
        raise BagError(msg) from exc


class RecorderNode(Node):
    """Records ``topics`` into the bag ``bag``; see the module notes.

    Parameters (read-only)
    ----------------------
    bag : str
        Output bag directory; must not exist.
    storage : str
        ``mcap`` (default) or ``sqlite3``.
    topics : list of str
        Fully qualified topics to record; ``/clock`` is added under ``use_sim_time``.
    flush_interval : float
        Longest time, in s, before a received message is flushed (default 1 s;
        the flush timer runs every tenth of it, so within 1.1 intervals).
    queue_depth : int
        History depth of each subscription, messages (default 10000: 10 s at
        1 kHz, so a recorder stalled by other load catches up without loss).
    discovery_interval : float
        Period, in s, of the graph poll for the topics (steady clock, default 0.1 s).
    parameter_nodes : list of str
        Nodes whose parameters name the run (default the controller and the
        trajectory node).
    ready_topics : list of str
        Once each of these has delivered a message, or is subscribed while it has
        no publisher, ``ready`` is printed on stdout (for a launcher that must not
        start a run before; default none).
    duration : float
        Stop after recording this long, s of node time (0, the default: until
        stopped by a signal).
    duration_from : str
        The topic (one of ``topics``) whose first message starts ``duration``;
        empty (default): the recorder's start (its first ``/clock`` under sim time).

    Raises
    ------
    BagError
        The bag cannot be created (before any subscription is made).
    ValueError
        A parameter is invalid (the message names it, its value and what is allowed).

    """

    def __init__(self) -> None:
        # No parameter services: they are read-only, and every entity costs the
        # executor time on each message.
        super().__init__(NODE_NAME, start_parameter_services=False)
        self._log = get_logger(self.get_name())
        read_only = ParameterDescriptor(read_only=True)
        bag = str(self.declare_parameter("bag", "", read_only).value)
        storage = str(self.declare_parameter("storage", StorageFormat.MCAP.value, read_only).value)
        recorded = list(
            self.declare_parameter("topics", list(topics.RECORDED_TOPICS), read_only).value
        )
        flush_interval_s = float(
            self.declare_parameter("flush_interval", FLUSH_INTERVAL_S, read_only).value
        )
        self._depth = int(
            self.declare_parameter("queue_depth", DEFAULT_QUEUE_DEPTH, read_only).value
        )
        discovery_s = float(
            self.declare_parameter(
                "discovery_interval", DEFAULT_DISCOVERY_INTERVAL_S, read_only
            ).value
        )
        parameter_nodes = [
            topics.node_path(name)  # as /parameter_events names nodes
            for name in self.declare_parameter(
                "parameter_nodes", list(PARAMETER_NODES), read_only
            ).value
        ]
        ready = self.declare_parameter("ready_topics", Parameter.Type.STRING_ARRAY, read_only)
        self._ready_topics = set(ready.value or ())
        duration_s = float(self.declare_parameter("duration", 0.0, read_only).value)
        self._duration_from = str(self.declare_parameter("duration_from", "", read_only).value)
        sim_time = bool(self.get_parameter("use_sim_time").value)
        if sim_time and CLOCK_TOPIC not in recorded:
            recorded.append(CLOCK_TOPIC)
        self._topics = _checked(bag, storage, recorded, self._depth, discovery_s)
        if unknown := sorted(self._ready_topics - set(self._topics)):
            msg = f"parameter ready_topics: {unknown} are not in topics {self._topics}"
            raise ValueError(msg)
        self._duration_ns = _duration_ns(duration_s, self._duration_from, self._topics)
        if self._duration_ns and not self._duration_from and sim_time:
            self._duration_from = CLOCK_TOPIC  # sim time is 0 until the first /clock
        self._stop_at_ns: int | None = None
        self._started_s = 0.0
        self.finished = False
        """Set once ``duration`` has elapsed: the spin loop then drains and stops."""
        # The bag opens after every check and before any subscription: a start error
        # leaves nothing behind and nothing half-recorded.
        self.writer = BagWriter(
            bag, storage=StorageFormat(storage), flush_interval_s=flush_interval_s
        )
        self._recording: dict[str, tuple[Subscription, str]] = {}
        self._failed: set[str] = set()
        # Two clients per node (list, get), destroyed once its parameters are stored: each
        # entity costs the executor time on every message.
        self._parameter_nodes = frozenset(parameter_nodes)
        self._parameter_clients = {
            name: (
                self.create_client(ListParameters, f"{name}/list_parameters"),
                self.create_client(GetParameters, f"{name}/get_parameters"),
            )
            for name in parameter_nodes
        }
        self._asked: set[str] = set()
        self._run_parameters: dict[str, dict[str, object]] = {}
        self._parameter_changes: list[list[object]] = []
        steady = Clock(clock_type=ClockType.STEADY_TIME)  # runs before /clock exists
        self.create_timer(discovery_s, self._discover, clock=steady)
        self.create_timer(
            flush_interval_s * FLUSH_TIMER_FRACTION, self.writer.flush_if_due, clock=steady
        )
        self.create_subscription(
            ParameterEvent,
            topics.PARAMETER_EVENTS_TOPIC,
            self._on_parameter_event,
            qos_profile_parameter_events,
        )
        if self._duration_ns and not self._duration_from:
            self._start_duration()
        if self._duration_ns:
            self.create_timer(discovery_s, self._check_duration, clock=steady)
        self._log.info(
            f"recording {', '.join(self._topics)} into {bag} ({storage}, flush every "
            f"{flush_interval_s:g} s)"
        )

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic not in self._topics or topic in self._recording or topic in self._failed:
                continue
            qos = self._request(topic)
            if qos is None:
                continue
            try:
                self._subscribe(topic, types, qos)
            except BagError as exc:
                self._failed.add(topic)
                self._log.error(f"not recording {topic}: {exc}")
        if self._ready_topics and all(self._listening(t) for t in self._ready_topics):
            self._ready_topics = set()  # say it once
            _say("ready")
        for name, (lister, getter) in self._parameter_clients.items():
            if name not in self._asked and lister.service_is_ready() and getter.service_is_ready():
                self._asked.add(name)
                future = lister.call_async(ListParameters.Request())
                future.add_done_callback(functools.partial(self._on_names, name))

    def _listening(self, topic: str) -> bool:
        """Whether ``topic`` reaches the bag: a message arrived, or it has no publisher yet.

        A subscription that sees a publisher is not enough: the publisher may not have
        seen the subscription yet, and sends it nothing until it has.
        """
        if topic in self.writer.topics:
            return True
        return topic in self._recording and not self.get_publishers_info_by_topic(topic)

    def _request(self, topic: str) -> QoSProfile | None:
        """QoS to subscribe ``topic`` with now, or None to wait for a publisher."""
        if publishers := self.get_publishers_info_by_topic(topic):
            return subscription_qos(publishers, self._depth)
        # No publisher yet. If every subscriber is reliable, any publisher that serves
        # them is reliable: subscribe now, so a message sent once, as soon as its
        # publisher starts (a trajectory), is not missed.
        subscribers = self.get_subscriptions_info_by_topic(topic)
        if subscribers and all(
            s.qos_profile.reliability == ReliabilityPolicy.RELIABLE for s in subscribers
        ):
            return QoSProfile(
                history=HistoryPolicy.KEEP_LAST,
                depth=self._depth,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.VOLATILE,
            )
        return None

    def _subscribe(self, topic: str, types: list[str], qos: QoSProfile) -> None:
        if len(types) != 1:
            msg = f"topic {topic}: on the graph with several types {types}"
            raise BagError(msg)
        check_topic_type(topic, types[0])
        cls = message_class(types[0])
        subscription = self.create_subscription(
            cls, topic, functools.partial(self._record, topic), qos, raw=True
        )
        self._recording[topic] = (subscription, types[0])
        self._log.info(
            f"recording {topic} [{types[0]}] ({qos.reliability.name.lower()}, "
            f"{qos.durability.name.lower()}, depth {qos.depth})"
        )

    def _record(self, topic: str, data: bytes) -> None:
        if topic not in self._failed:
            if topic not in self.writer.topics and not self._register(topic):
                return
            now = self.get_clock().now().nanoseconds
            self.writer.write(topic, now, data)
            if self._duration_ns:
                if self._stop_at_ns is None and topic == self._duration_from:
                    self._start_duration(now)
                self._check_duration(now)

    def _start_duration(self, now_ns: int | None = None) -> None:
        start = self.get_clock().now().nanoseconds if now_ns is None else now_ns
        self._stop_at_ns = start + self._duration_ns
        self._started_s = time.monotonic()
        _say("started")

    def _check_duration(self, now_ns: int | None = None) -> None:
        """Finish once ``duration`` has elapsed (from a message, or the timer when none come)."""
        if self.finished or self._stop_at_ns is None:
            return
        now = self.get_clock().now().nanoseconds if now_ns is None else now_ns
        if now >= self._stop_at_ns:
            self.finished = True
            _say(f"finished {time.monotonic() - self._started_s:.6f}")

    def _register(self, topic: str) -> bool:
        """Add ``topic`` to the bag with its publishers' QoS and type hash (first message)."""
        subscription, msgtype = self._recording[topic]
        publishers = self.get_publishers_info_by_topic(topic)
        hashes = sorted({str(p.topic_type_hash) for p in publishers} - {"INVALID"})
        type_hash = hashes[0] if len(hashes) == 1 else None
        problem = ""
        if len(hashes) > 1:
            problem = f"publishers announce different type hashes {hashes}"
        else:
            try:
                check_topic_type(topic, msgtype, type_hash)
            except BagError as exc:
                problem = str(exc)
        if problem:
            self._failed.add(topic)
            self.destroy_subscription(subscription)
            self._log.error(f"not recording {topic}: {problem}")
            return False
        self.writer.add_topic(
            topic,
            msgtype,
            offered_qos=[bag_qos(p.qos_profile) for p in publishers],
            type_hash=type_hash,
        )
        return True

    def _on_names(self, name: str, future: Future) -> None:
        response = future.result()
        if response is None:
            self._asked.discard(name)  # ask again on the next discovery
            return
        names = list(response.result.names)
        future = self._parameter_clients[name][1].call_async(GetParameters.Request(names=names))
        future.add_done_callback(functools.partial(self._on_values, name, names))

    def _on_values(self, name: str, names: list[str], future: Future) -> None:
        response = future.result()
        if response is None:
            self._asked.discard(name)
            return
        self._run_parameters[name] = {
            key: parameter_value_to_python(value)
            for key, value in zip(names, response.values, strict=True)
        }
        self.writer.set_custom_data(
            PARAMETERS_KEY, json.dumps(self._run_parameters, sort_keys=True, default=repr)
        )
        for client in self._parameter_clients.pop(name):
            self.destroy_client(client)
        self._log.info(f"run parameters of {name} stored ({len(names)})")

    def _on_parameter_event(self, event: ParameterEvent) -> None:
        if event.node not in self._parameter_nodes:
            return
        stamp = self.get_clock().now().nanoseconds
        # Declarations (new_parameters) are a node starting up, not a change of the run.
        for parameter in event.changed_parameters:
            value = parameter_value_to_python(parameter.value)
            self._parameter_changes.append([stamp, event.node, parameter.name, value])
        for parameter in event.deleted_parameters:
            self._parameter_changes.append([stamp, event.node, parameter.name, None])
        self.writer.set_custom_data(
            PARAMETER_CHANGES_KEY, json.dumps(self._parameter_changes, default=repr)
        )


def _say(line: str) -> None:
    """A line of the launcher protocol on stdout (``ready``, ``started``, ``finished``)."""
    sys.stdout.write(line + "\n")
    sys.stdout.flush()


def _duration_ns(duration_s: float, duration_from: str, recorded: list[str]) -> int:
    """``duration`` in ns after checking it and ``duration_from`` (ValueError names a bad one)."""
    if not (math.isfinite(duration_s) and duration_s >= 0.0):
        msg = f"parameter duration = {duration_s!r}: must be a finite time >= 0 s (0: no limit)"
        raise ValueError(msg)
    if duration_from and duration_from not in recorded:
        msg = f"parameter duration_from = {duration_from!r}: not in topics {recorded}"
        raise ValueError(msg)
    return round(duration_s * 1e9)


def _checked(
    bag: str, storage: str, recorded: list[str], depth: int, discovery_s: float
) -> list[str]:
    """The topics to record, after checking every parameter (ValueError names a bad one)."""
    if not bag:
        msg = "parameter bag: required (the output bag directory, which must not exist)"
        raise ValueError(msg)
    allowed = ", ".join(s.value for s in StorageFormat)
    if storage not in {s.value for s in StorageFormat}:
        msg = f"parameter storage = {storage!r}: must be one of {allowed}"
        raise ValueError(msg)
    if not recorded or not all(t.startswith("/") for t in recorded):
        msg = f"parameter topics = {recorded!r}: must be a non-empty list of names starting '/'"
        raise ValueError(msg)
    if depth < 1:
        msg = f"parameter queue_depth = {depth}: must be >= 1"
        raise ValueError(msg)
    if not discovery_s > 0.0:
        msg = f"parameter discovery_interval = {discovery_s}: must be > 0 s"
        raise ValueError(msg)
    return list(dict.fromkeys(recorded))


def main(args: list[str] | None = None) -> int:
    """Entry point of ``recorder_node``: 0 after a clean close, 1 on an error."""
    stop = common.init(args)
    try:
        node = RecorderNode()
    except (BagError, ParameterException, ValueError) as exc:
        print(f"recorder_node: {exc}", file=sys.stderr)  # noqa: T201 - before any logger output
        try_shutdown()
        return 1
    failure: BagError | None = None
    # common.spin's SingleThreadedExecutor, not rclpy's EventsExecutor: that costs a
    # third of the CPU per message, but it lost messages of keep-last-1 publishers
    # under CPU contention (the lockstep test failed one run in four; none in 24 with this).
    try:
        common.spin(node, stop, drain=lambda: node.writer.message_count)
    except BagError as exc:
        failure = exc
    finally:
        status = _close(node.writer, failure)
        ros_node: Node = node  # mypy excludes rclpy's untyped calls only when made through Node
        ros_node.destroy_node()
        try_shutdown()
        stop.ignore_from_now()
    return status


def _close(writer: BagWriter, failure: BagError | None) -> int:
    """Close the bag (or, after a failed write, leave it as flushed); the exit status."""
    if failure is None:
        try:
            writer.close()
        except BagError as exc:
            failure = exc
    if failure is not None:
        writer.abort()
        print(f"recorder_node: {failure}", file=sys.stderr)  # noqa: T201 - the context may be down
        return 1
    counts = ", ".join(f"{t} {n}" for t, n in writer.topic_counts().items()) or "no topics"
    print(  # noqa: T201 - the ROS logger is gone after a signal
        f"recorder_node: closed {writer.path}: {writer.message_count} messages ({counts})",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
