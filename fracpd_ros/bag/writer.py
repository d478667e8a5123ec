"""Writing rosbag2 bags that ROS 2 Jazzy reads as its own, with the ``rosbags`` library.

MCAP storage by default (Jazzy's default; ``rosbags``' own default is sqlite3),
sqlite3 as an option, metadata version 9. Messages are stored as the CDR bytes
received, with the Jazzy message definitions and RIHS01 type hashes taken from
``rosbags``' ROS 2 Jazzy typestore (equal to the hashes the Jazzy messages ship).

What differs from plain ``rosbags.rosbag2.Writer``, to match rosbag2 Jazzy:

- MCAP channels carry ``topic_type_hash`` next to ``offered_qos_profiles`` in
  their metadata (rosbag2's MCAP plugin reads both).
- ``ros_distro`` is ``jazzy`` (the distribution whose definitions the bag holds),
  in metadata.yaml, the MCAP ``rosbag2`` metadata record and the sqlite3 schema table.
- Data reach the file at least every ``flush_interval_s`` (see :class:`BagWriter`).

These are overrides of ``rosbags`` internals; they live in
:mod:`fracpd_ros.bag._rosbags_compat`, with the rosbags version they were written for.
"""

from __future__ import annotations

import contextlib
import math
import sqlite3
import time
from enum import StrEnum
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Final, Self

from rosbags.rosbag2 import StoragePlugin, WriterError
from rosbags.typesys import Stores, get_typestore

from fracpd_ros.bag._rosbags_compat import JazzyWriter
from fracpd_ros.bag.errors import BagError

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence
    from types import TracebackType

    from rosbags.interfaces import Connection, Qos
    from rosbags.typesys.store import Typestore

FLUSH_INTERVAL_S: Final = 1.0
"""Default longest time, in s, between a message being written and it reaching the file."""
METADATA_VERSION: Final = 9

_STORAGE_ERRORS = (OSError, sqlite3.Error, WriterError)


class StorageFormat(StrEnum):
    """rosbag2 storage plugin of a bag."""

    MCAP = "mcap"
    SQLITE3 = "sqlite3"

    @property
    def suffix(self) -> str:
        """Name suffix of the plugin's storage files: ``.mcap`` or ``.db3``."""
        return ".db3" if self is StorageFormat.SQLITE3 else ".mcap"


@cache
def jazzy_typestore() -> Typestore:
    """``rosbags``' typestore of the ROS 2 Jazzy standard messages (built once)."""
    return get_typestore(Stores.ROS2_JAZZY)


def check_topic_type(topic: str, msgtype: str, type_hash: str | None = None) -> None:
    """Raise :class:`BagError` unless ``msgtype`` is a Jazzy message (with hash ``type_hash``).

    Parameters
    ----------
    topic : str
        Topic name, for the message.
    msgtype : str
        ROS 2 type, e.g. ``sensor_msgs/msg/JointState``.
    type_hash : str, optional
        RIHS01 hash the publishers announce (not checked if None).

    """
    store = jazzy_typestore()
    if msgtype not in store.types:
        msg = (
            f"topic {topic}: type {msgtype!r} is not a ROS 2 Jazzy standard message; "
            "the bag writer has no definition for it"
        )
        raise BagError(msg)
    expected = store.hash_rihs01(msgtype)
    if type_hash is not None and type_hash != expected:
        msg = (
            f"topic {topic}: type {msgtype} has hash {type_hash} on the graph but "
            f"{expected} in ROS 2 Jazzy; the bag would carry the wrong definition"
        )
        raise BagError(msg)


_PLUGINS: Final = {
    StorageFormat.MCAP: StoragePlugin.MCAP,
    StorageFormat.SQLITE3: StoragePlugin.SQLITE3,
}


class BagWriter:
    """A new rosbag2 bag (metadata v9) of serialized CDR messages.

    Parameters
    ----------
    path : pathlib.Path or str
        Bag directory; it must not exist (a bag is never overwritten). Missing
        parents are created.
    storage : StorageFormat
        ``mcap`` (default, as ROS 2 Jazzy) or ``sqlite3``.
    flush_interval_s : float
        Flush period, s, > 0: :meth:`write` (and :meth:`flush_if_due`, to call
        from a timer when messages pause) flushes once the last flush is this
        old. A writer killed without :meth:`close` (SIGKILL) keeps what was
        flushed: MCAP up to the last complete chunk (one chunk per flush, or per
        MiB), sqlite3 up to the last commit (one commit per flush). Without
        fsync: a killed process loses nothing flushed, a power cut may.
    clock : collections.abc.Callable
        Monotonic time in s, for the flush deadline.

    Raises
    ------
    BagError
        The directory exists, cannot be created, or the storage file cannot be
        created (the message says which, and why).

    Notes
    -----
    Every failure to write is raised as :class:`BagError`, never dropped: the
    writer then refuses further messages, and the file keeps what was flushed
    before the failure (read it with :class:`fracpd_ros.bag.BagReader`, or make a
    closed copy with :func:`fracpd_ros.bag.recover_bag`).

    """

    def __init__(
        self,
        path: Path | str,
        *,
        storage: StorageFormat = StorageFormat.MCAP,
        flush_interval_s: float = FLUSH_INTERVAL_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.path = Path(path)
        if not (math.isfinite(flush_interval_s) and flush_interval_s > 0.0):
            msg = f"flush_interval_s = {flush_interval_s!r}: must be a finite time > 0 s"
            raise BagError(msg)
        if self.path.exists() or self.path.is_symlink():
            msg = f"bag {self.path}: exists; a bag is never overwritten, choose a new directory"
            raise BagError(msg)
        self.storage = StorageFormat(storage)
        self.flush_interval_s = float(flush_interval_s)
        self._clock = clock
        self._writer = JazzyWriter(
            self.path, version=METADATA_VERSION, storage_plugin=_PLUGINS[storage]
        )
        try:
            self._writer.open()
        except _STORAGE_ERRORS as exc:
            self._remove_empty_directory()
            msg = f"bag {self.path}: cannot create the bag: {_reason(exc)}"
            raise BagError(msg) from exc
        self._connections: dict[str, Connection] = {}
        self._flushed_count = 0
        self._last_flush = clock()
        self._failure: BagError | None = None
        self._closed = False

    def _remove_empty_directory(self) -> None:
        if self.path.is_dir() and not any(self.path.iterdir()):
            self.path.rmdir()

    @property
    def storage_file(self) -> Path:
        """The storage file inside the bag directory (``<name>.mcap`` or ``<name>.db3``)."""
        return self.path / f"{self.path.name}{self.storage.suffix}"

    @property
    def message_count(self) -> int:
        """Messages accepted so far."""
        return sum(self._writer.message_count(c) for c in self._connections.values())

    @property
    def flushed_count(self) -> int:
        """Messages handed to the operating system (readable after a kill)."""
        return self._flushed_count

    def topic_counts(self) -> dict[str, int]:
        """Messages accepted so far on each topic."""
        return {topic: self._writer.message_count(c) for topic, c in self._connections.items()}

    @property
    def topics(self) -> tuple[str, ...]:
        """Topics added, in order."""
        return tuple(self._connections)

    def _check_usable(self) -> None:
        if self._failure is not None:
            msg = f"bag {self.path}: not writable after an earlier failure ({self._failure})"
            raise BagError(msg)
        if self._closed:
            msg = f"bag {self.path}: already closed"
            raise BagError(msg)

    def _fail(self, action: str, exc: BaseException) -> BagError:
        self._failure = BagError(
            f"bag {self.path}: {action} failed: {_reason(exc)}. {self._flushed_count} of "
            f"{self.message_count} accepted messages were flushed before the failure and stay "
            "readable; the others are lost, and no further message is written"
        )
        return self._failure

    def add_topic(
        self,
        topic: str,
        msgtype: str,
        *,
        offered_qos: Sequence[Qos] = (),
        type_hash: str | None = None,
    ) -> None:
        """Register a topic before writing messages on it.

        Parameters
        ----------
        topic : str
            Fully qualified topic name.
        msgtype : str
            ROS 2 type, e.g. ``sensor_msgs/msg/JointState``; must be a Jazzy standard message.
        offered_qos : collections.abc.Sequence of rosbags.interfaces.Qos
            QoS profiles of the topic's publishers (stored for ``ros2 bag play``).
        type_hash : str, optional
            RIHS01 hash the publishers announce; checked against Jazzy's definition.

        Raises
        ------
        BagError
            Topic already added, unknown type, hash mismatch, or a storage error.

        """
        self._check_usable()
        if topic in self._connections:
            msg = f"topic {topic}: already in bag {self.path}"
            raise BagError(msg)
        check_topic_type(topic, msgtype, type_hash)
        store = jazzy_typestore()
        try:
            self._connections[topic] = self._writer.add_connection(
                topic, msgtype, typestore=store, offered_qos_profiles=offered_qos
            )
        except _STORAGE_ERRORS as exc:
            action = f"adding topic {topic}"
            raise self._fail(action, exc) from exc

    def set_custom_data(self, key: str, value: str) -> None:
        """Set ``custom_data[key]`` of the metadata (written by :meth:`close`)."""
        self._check_usable()
        self._writer.set_custom_data(key, value)

    def write(self, topic: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        """Append one serialized (CDR) message received at ``timestamp_ns`` (ns).

        Flushes when the last flush is ``flush_interval_s`` old.

        Raises
        ------
        BagError
            Unknown topic, or the storage failed (disk full, I/O error).

        """
        self._check_usable()
        connection = self._connections.get(topic)
        if connection is None:
            msg = f"topic {topic}: not added to bag {self.path}"
            raise BagError(msg)
        try:
            self._writer.write(connection, timestamp_ns, data)
        except _STORAGE_ERRORS as exc:
            action = f"writing a message on {topic}"
            raise self._fail(action, exc) from exc
        if self._clock() - self._last_flush >= self.flush_interval_s:
            self.flush()

    def flush(self) -> None:
        """Hand every accepted message to the operating system now."""
        self._check_usable()
        try:
            self._writer.flush()
        except _STORAGE_ERRORS as exc:
            action = "flushing"
            raise self._fail(action, exc) from exc
        self._last_flush = self._clock()
        self._flushed_count = self.message_count

    def flush_if_due(self) -> None:
        """:meth:`flush` if the last flush is ``flush_interval_s`` old (call from a timer)."""
        if self._clock() - self._last_flush >= self.flush_interval_s:
            self.flush()

    def close(self) -> None:
        """Write the index, the summary and metadata.yaml; the bag is then complete.

        Raises
        ------
        BagError
            The writer failed earlier (the file is left as flushed), or closing failed.

        """
        if self._closed:
            return
        if self._failure is not None:
            self.abort()
            raise self._failure
        try:
            self._writer.close()
        except _STORAGE_ERRORS as exc:
            action = "closing"
            error = self._fail(action, exc)
            self.abort()
            raise error from exc
        self._closed = True

    def abort(self) -> None:
        """Release the storage without closing the bag: it keeps what was flushed.

        Storage errors here are not raised: abort follows a failure that was.
        """
        with contextlib.suppress(*_STORAGE_ERRORS):
            self._writer.abort()
        self._closed = True

    def __enter__(self) -> Self:
        """Use as a context manager: close on success, abort on an exception."""
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc_value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        """Close the bag, or abort it if the block raised."""
        if exc_type is None:
            self.close()
        elif not self._closed:
            self.abort()


def _reason(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.strerror:
        return f"{exc.strerror} ({exc.filename})" if exc.filename else exc.strerror
    return str(exc)
