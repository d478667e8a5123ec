"""The topics of a bag as numpy time series.

Each topic becomes a :class:`TopicSeries`: receive times (ns), header stamps
where the type has a header, and one float column per value:

- ``std_msgs/msg/Float64MultiArray``: a column per value, named from the
  layout's labels when each dimension's label lists its entries, comma-separated:
  ``<row>.<column>`` for two dimensions (the controller state: joints x fields,
  e.g. ``axis.error``), the entries for one; else ``"0"``, ``"1"``, …. Messages
  that share a layout (every message of a run) are decoded as one numpy block.
- ``sensor_msgs/msg/JointState``: ``<joint>.position``, ``<joint>.velocity``,
  ``<joint>.effort`` for the joints present, matched by name in every message
  (NaN where a message lacks the joint or the field).
- ``rosgraph_msgs/msg/Clock``: the clock as ``stamp_ns``.
- any other type: receive times only (decode its messages with :func:`load_messages`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Final, TypeVar, cast

import numpy as np

from fracpd_ros.aliases import FloatArray, IntArray
from fracpd_ros.bag.errors import BagError
from fracpd_ros.bag.reader import BagInfo, BagReader
from fracpd_ros.bag.writer import jazzy_typestore
from fracpd_ros.loop.controller_state import LABEL_SEPARATOR, Dimension, column_name, parse_layout

if TYPE_CHECKING:
    from collections.abc import Callable, Collection, Sequence
    from pathlib import Path

_T = TypeVar("_T")
Decoded = tuple[IntArray | None, dict[str, FloatArray]]
"""Header stamps (or None) and float columns of one topic's messages."""

NS_PER_S: Final = 1_000_000_000
FLOAT64_ARRAY: Final = "std_msgs/msg/Float64MultiArray"
JOINT_STATE: Final = "sensor_msgs/msg/JointState"
CLOCK: Final = "rosgraph_msgs/msg/Clock"
_JOINT_FIELDS: Final = ("position", "velocity", "effort")


@dataclass(frozen=True, slots=True)
class TopicSeries:
    """One topic as arrays of equal length (one entry per message).

    Attributes
    ----------
    topic : str
        Topic name.
    msgtype : str
        ROS 2 message type.
    log_time_ns : numpy.ndarray
        Receive time of each message (int64, ns, the recorder's clock).
    stamp_ns : numpy.ndarray or None
        ``header.stamp`` (``clock`` for Clock) of each message, int64 ns; None
        for types without one.
    columns : dict of str to numpy.ndarray
        Float columns (units of the message fields: rad, rad/s, N·m, …).

    """

    topic: str
    msgtype: str
    log_time_ns: IntArray
    stamp_ns: IntArray | None = None
    columns: dict[str, FloatArray] = field(default_factory=dict)

    def __len__(self) -> int:
        """Number of messages."""
        return int(self.log_time_ns.size)

    def column(self, name: str) -> FloatArray:
        """Column ``name``, or a :class:`BagError` that lists the columns there are."""
        return _entry(self.columns, name, f"topic {self.topic}: no value {name!r} (values")


@dataclass(frozen=True, slots=True)
class BagSeries:
    """The requested topics of a bag as time series, with what the bag says about itself."""

    info: BagInfo
    topics: dict[str, TopicSeries]

    def topic(self, name: str) -> TopicSeries:
        """Series of topic ``name``, or a :class:`BagError` naming the bag and its topics."""
        return _entry(self.topics, name, f"bag {self.info.path}: no topic {name} loaded (loaded")


def _entry(entries: dict[str, _T], name: str, missing: str) -> _T:
    """``entries[name]``, or a :class:`BagError` ``missing: <the names there are>)``."""
    try:
        return entries[name]
    except KeyError:
        msg = f"{missing}: {', '.join(entries) or 'none'})"
        raise BagError(msg) from None


def _stamp_ns(stamp: Any) -> int:  # noqa: ANN401 - rosbags message objects are dynamic
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def _deserialize(blobs: Sequence[bytes], msgtype: str) -> list[Any]:
    store = jazzy_typestore()
    return [store.deserialize_cdr(blob, msgtype) for blob in blobs]


def _array_labels(message: Any) -> list[str]:  # noqa: ANN401 - rosbags message objects are dynamic
    """Column names from the layout: ``row.column`` for a labelled 2-D layout, else positions."""
    dims = [Dimension(str(d.label), int(d.size), int(d.stride)) for d in message.layout.dim]
    size = len(message.data)
    if (parsed := parse_layout(dims)) is not None and len(parsed[0]) * len(parsed[1]) == size:
        rows, fields = parsed
        return [column_name(row, field) for row in rows for field in fields]
    if len(dims) == 1 and dims[0].size == size:
        names = dims[0].label.split(LABEL_SEPARATOR)
        if len(names) == size:
            return names
    return [str(k) for k in range(size)]


def _float_arrays(blobs: Sequence[bytes]) -> Decoded:
    first = cast("Any", jazzy_typestore().deserialize_cdr(blobs[0], FLOAT64_ARRAY))
    labels = _array_labels(first)
    width = len(labels)
    size = len(blobs[0])
    head = size - 8 * width  # layout + element count; the doubles end the message
    if all(len(b) == size for b in blobs) and width:
        block = np.frombuffer(b"".join(blobs), dtype=np.uint8).reshape(len(blobs), size)
        if np.array_equal(block[:, :head], np.broadcast_to(block[0, :head], (len(blobs), head))):
            values = np.ascontiguousarray(block[:, head:]).view("<f8").astype(np.float64)
            return None, {label: values[:, k] for k, label in enumerate(labels)}
    # Layouts vary between messages: decode each, and keep the first message's columns.
    rows = np.full((len(blobs), width), np.nan)
    for k, message in enumerate(_deserialize(blobs, FLOAT64_ARRAY)):
        if _array_labels(message) == labels:
            rows[k] = message.data
    return None, {label: rows[:, k] for k, label in enumerate(labels)}


def _joint_states(blobs: Sequence[bytes]) -> Decoded:
    messages = _deserialize(blobs, JOINT_STATE)
    joints = list(dict.fromkeys(str(name) for m in messages for name in m.name))
    columns = {f"{j}.{f}": np.full(len(messages), np.nan) for j in joints for f in _JOINT_FIELDS}
    for k, message in enumerate(messages):
        for fname in _JOINT_FIELDS:
            values = getattr(message, fname)
            if len(values) != len(message.name):
                continue  # an empty field (or a malformed one) leaves NaN
            for name, value in zip(message.name, values, strict=True):
                columns[f"{name}.{fname}"][k] = value
    stamps = np.array([_stamp_ns(m.header.stamp) for m in messages], dtype=np.int64)
    return stamps, columns


def _clock(blobs: Sequence[bytes]) -> Decoded:
    stamps = [_stamp_ns(m.clock) for m in _deserialize(blobs, CLOCK)]
    return np.array(stamps, dtype=np.int64), {}


_DECODERS: Final[dict[str, Callable[[Sequence[bytes]], Decoded]]] = {
    FLOAT64_ARRAY: _float_arrays,
    JOINT_STATE: _joint_states,
    CLOCK: _clock,
}


def load_series(path: Path | str, topics: Collection[str] | None = None) -> BagSeries:
    """Load ``topics`` of the bag at ``path`` (all if None) as :class:`TopicSeries`.

    Works on closed bags and on bags whose writer was killed (up to its last flush).

    Raises
    ------
    BagError
        The bag cannot be read, or a requested topic is not in it.

    """
    with BagReader(path) as reader:
        blobs: dict[str, list[bytes]] = {}
        times: dict[str, list[int]] = {}
        for message in reader.messages(topics):
            blobs.setdefault(message.topic, []).append(message.data)
            times.setdefault(message.topic, []).append(message.log_time_ns)
        info = reader.info
    wanted = info.topics if topics is None else topics
    series: dict[str, TopicSeries] = {}
    for topic in wanted:
        msgtype = info.topics[topic].msgtype
        log_time = np.array(times.get(topic, []), dtype=np.int64)
        decoder = _DECODERS.get(msgtype)
        if decoder is None or not blobs.get(topic):
            series[topic] = TopicSeries(topic, msgtype, log_time)
            continue
        stamps, columns = decoder(blobs[topic])
        series[topic] = TopicSeries(topic, msgtype, log_time, stamps, columns)
    return BagSeries(info, series)


def load_messages(path: Path | str, topic: str) -> list[tuple[int, Any]]:
    """Messages of ``topic`` decoded with the Jazzy typestore: (receive time ns, message)."""
    with BagReader(path) as reader:
        raw = list(reader.messages([topic]))
        msgtype = reader.info.topics[topic].msgtype
    decoded = _deserialize([m.data for m in raw], msgtype) if raw else []
    return [(m.log_time_ns, message) for m, message in zip(raw, decoded, strict=True)]
