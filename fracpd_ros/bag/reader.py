"""Reading rosbag2 bags, including bags whose writer was killed before closing them.

A closed bag (it has ``metadata.yaml``) is read with ``rosbags``' Reader. A bag
that was never closed (writer killed, power cut, disk full) has no
metadata.yaml, and its storage file no index:

- MCAP: no summary and no footer, so ``rosbags``' Reader and ``mcap``'s seeking
  reader reject it ("File end magic is invalid"); ``mcap``'s ``NonSeekingReader``
  (``log_time_order=False``) streams it up to the last complete chunk, then
  raises ``EndOfFile``; rosbag2's C++ reader falls back to a scan. Here the
  records are scanned up to the last complete one: every flushed chunk is read.
- sqlite3: the database holds every committed flush; a transaction cut by the
  kill is rolled back (on a private copy, so the original stays as it was).

:func:`recover_bag` writes such a bag out again as a closed, indexed bag.
"""

from __future__ import annotations

import shutil
import sqlite3
import struct
import tempfile
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple, Self, cast

from rosbags.rosbag2 import Reader, ReaderError
from rosbags.rosbag2.metadata import parse_qos

from fracpd_ros.bag.errors import BagError
from fracpd_ros.bag.writer import BagWriter, StorageFormat

if TYPE_CHECKING:
    from collections.abc import Collection, Iterator
    from types import TracebackType

    from rosbags.interfaces import Connection, ConnectionExtRosbag2, Qos

_MCAP_MAGIC = b"\x89MCAP0\r\n"
_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK, _OP_DATA_END = 0x03, 0x04, 0x05, 0x06, 0x0F
_RECORD_HEAD = 9  # opcode (1 byte) + length (uint64)
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")
_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_CHUNK_HEAD = struct.Struct("<QQQI")  # start time, end time, uncompressed size, crc


@dataclass(frozen=True, slots=True)
class TopicInfo:
    """One topic of a bag.

    Attributes
    ----------
    topic : str
        Topic name.
    msgtype : str
        ROS 2 message type.
    message_count : int
        Messages on the topic.
    type_hash : str
        RIHS01 type description hash ('' if the bag does not hold one).
    offered_qos : tuple of rosbags.interfaces.Qos
        QoS profiles of the recorded publishers.

    """

    topic: str
    msgtype: str
    message_count: int
    type_hash: str
    offered_qos: tuple[Qos, ...]


@dataclass(frozen=True, slots=True)
class BagInfo:
    """What a bag holds.

    Attributes
    ----------
    path : pathlib.Path
        Bag directory.
    storage : StorageFormat
        Storage plugin.
    closed : bool
        The writer closed the bag (metadata.yaml and index written); False for a
        bag read back from a killed writer (up to its last flush).
    message_count : int
        Messages in the bag.
    start_ns, end_ns : int
        Receive time of the first and of the last message, ns (0 if empty).
    topics : dict of str to TopicInfo
        Topics by name.
    custom_data : dict of str to str
        metadata.yaml ``custom_data`` (empty for a bag that was not closed).
    ros_distro : str
        Distribution recorded in the metadata ('' if none).

    """

    path: Path
    storage: StorageFormat
    closed: bool
    message_count: int
    start_ns: int
    end_ns: int
    topics: dict[str, TopicInfo] = field(default_factory=dict)
    custom_data: dict[str, str] = field(default_factory=dict)
    ros_distro: str = ""


class RawMessage(NamedTuple):
    """One stored message: topic, receive time (ns) and its serialized CDR bytes."""

    topic: str
    log_time_ns: int
    data: bytes


def _storage_file(path: Path) -> tuple[StorageFormat, Path]:
    files = [*path.glob("*.mcap"), *path.glob("*.db3")]
    if len(files) != 1:
        found = ", ".join(sorted(f.name for f in files)) or "none"
        msg = f"bag {path}: expected one .mcap or .db3 storage file, found {found}"
        raise BagError(msg)
    storage = StorageFormat.MCAP if files[0].suffix == ".mcap" else StorageFormat.SQLITE3
    return storage, files[0]


def _topic_info(connection: Connection) -> TopicInfo:
    ext = cast("ConnectionExtRosbag2", connection.ext)  # rosbag2 bags only
    return TopicInfo(
        connection.topic,
        connection.msgtype,
        connection.msgcount,
        connection.digest,
        tuple(ext.offered_qos_profiles),
    )


class _McapScan:
    """Records of an MCAP file up to the last complete one, top level and inside chunks."""

    def __init__(self, path: Path, buffer: memoryview) -> None:
        if bytes(buffer[: len(_MCAP_MAGIC)]) != _MCAP_MAGIC:
            msg = f"{path}: not an MCAP file (bad magic)"
            raise BagError(msg)
        self.path = path
        self.buffer = buffer
        self.schemas: dict[int, str] = {}
        self.channels: dict[int, tuple[str, int, dict[str, str]]] = {}

    @staticmethod
    def _records(buffer: memoryview, start: int) -> Iterator[tuple[int, memoryview]]:
        pos = start
        while pos + _RECORD_HEAD <= len(buffer):
            end = pos + _RECORD_HEAD + _U64.unpack_from(buffer, pos + 1)[0]
            if end > len(buffer):
                return  # cut by the kill: everything before it is complete
            yield buffer[pos], buffer[pos + _RECORD_HEAD : end]
            pos = end

    @staticmethod
    def _string(body: memoryview, pos: int) -> tuple[str, int]:
        size = _U32.unpack_from(body, pos)[0]
        return bytes(body[pos + 4 : pos + 4 + size]).decode(), pos + 4 + size

    def _define(self, opcode: int, body: memoryview) -> None:
        if opcode == _OP_SCHEMA:
            name, _ = self._string(body, 2)
            self.schemas[_U16.unpack_from(body, 0)[0]] = name
        elif opcode == _OP_CHANNEL:
            channel_id, schema_id = _U16.unpack_from(body, 0)[0], _U16.unpack_from(body, 2)[0]
            topic, pos = self._string(body, 4)
            _, pos = self._string(body, pos)  # message encoding: always cdr for rosbag2
            end = pos + 4 + _U32.unpack_from(body, pos)[0]
            pos += 4
            metadata: dict[str, str] = {}
            while pos < end:
                key, pos = self._string(body, pos)
                metadata[key], pos = self._string(body, pos)
            self.channels[channel_id] = (topic, schema_id, metadata)

    def messages(self) -> Iterator[tuple[int, int, memoryview]]:
        """(channel id, log time in ns, CDR bytes) in file order; defines schemas/channels."""
        for opcode, body in self._records(self.buffer, len(_MCAP_MAGIC)):
            if opcode == _OP_DATA_END:
                return
            if opcode == _OP_CHUNK:
                yield from self._chunk(body)
            elif opcode == _OP_MESSAGE:
                yield self._message(body)
            else:
                self._define(opcode, body)

    def _chunk(self, body: memoryview) -> Iterator[tuple[int, int, memoryview]]:
        compression, pos = self._string(body, _CHUNK_HEAD.size)
        if compression:
            msg = f"{self.path}: chunk compression {compression!r} is not read by the salvage scan"
            raise BagError(msg)
        size = _U64.unpack_from(body, pos)[0]
        inner = body[pos + 8 : pos + 8 + size]
        for opcode, record in self._records(inner, 0):
            if opcode == _OP_MESSAGE:
                yield self._message(record)
            else:
                self._define(opcode, record)

    @staticmethod
    def _message(body: memoryview) -> tuple[int, int, memoryview]:
        channel_id, _, log_time, _ = _MESSAGE_HEAD.unpack_from(body, 0)
        return channel_id, log_time, body[_MESSAGE_HEAD.size :]


class BagReader:
    """Read a bag directory, closed or not (see the module notes).

    Use as a context manager; :attr:`info` describes the bag and
    :meth:`messages` yields its messages in receive-time order (file order for a
    bag that was not closed, which the recorder writes in receive order).

    Parameters
    ----------
    path : pathlib.Path or str
        Bag directory.

    Raises
    ------
    BagError
        Not a bag directory, or its storage cannot be read.

    """

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)
        if not self.path.is_dir():
            msg = f"bag {self.path}: no such directory"
            raise BagError(msg)
        self._stack = ExitStack()
        self._reader: Reader | None = None
        self._scan_file: Path | None = None
        try:
            self.info = self._open()
        except BaseException:
            self._stack.close()
            raise

    def _open(self) -> BagInfo:
        closed = (self.path / "metadata.yaml").is_file()
        storage, storage_file = _storage_file(self.path)
        if storage is StorageFormat.MCAP and not closed:
            self._scan_file = storage_file
            return self._scan_info(storage_file)
        source: Path = self.path
        if not closed:
            source = self._rolled_back_copy(storage_file)
        try:
            reader = Reader(source)
            reader.open()
        except (ReaderError, OSError) as exc:
            msg = f"bag {self.path}: cannot read: {exc}"
            raise BagError(msg) from exc
        self._stack.callback(reader.close)
        self._reader = reader
        metadata = reader.storage.metadata
        return BagInfo(
            path=self.path,
            storage=storage,
            closed=closed,
            message_count=reader.message_count,
            start_ns=reader.start_time if reader.message_count else 0,
            end_ns=reader.end_time - 1 if reader.message_count else 0,
            topics={c.topic: _topic_info(c) for c in reader.connections},
            custom_data=dict(metadata.custom or {}),
            ros_distro=metadata.ros_distro or "",
        )

    def _rolled_back_copy(self, database: Path) -> Path:
        """Copy of an unclosed sqlite3 bag with its cut transaction rolled back."""
        scratch = Path(self._stack.enter_context(tempfile.TemporaryDirectory()))
        for source in self.path.glob(f"{database.name}*"):  # the database and its journal
            shutil.copy2(source, scratch / source.name)
        copy = scratch / database.name
        try:
            with sqlite3.connect(copy) as connection:  # opening rolls a hot journal back
                connection.execute("SELECT count(*) FROM messages").fetchone()
        except sqlite3.Error as exc:
            msg = f"bag {self.path}: sqlite3 storage is unreadable: {exc}"
            raise BagError(msg) from exc
        return copy

    def _scan(self, storage_file: Path) -> _McapScan:
        try:
            content = storage_file.read_bytes()
        except OSError as exc:
            msg = f"bag {self.path}: cannot read {storage_file.name}: {exc.strerror}"
            raise BagError(msg) from exc
        return _McapScan(storage_file, memoryview(content))

    def _scan_info(self, storage_file: Path) -> BagInfo:
        scan = self._scan(storage_file)
        counts: dict[int, int] = {}
        first, last = 2**63 - 1, 0
        for channel_id, log_time, _ in scan.messages():
            counts[channel_id] = counts.get(channel_id, 0) + 1
            first, last = min(first, log_time), max(last, log_time)
        topics = {}
        for channel_id, (topic, schema_id, metadata) in scan.channels.items():
            topics[topic] = TopicInfo(
                topic=topic,
                msgtype=scan.schemas[schema_id],
                message_count=counts.get(channel_id, 0),
                type_hash=metadata.get("topic_type_hash", ""),
                offered_qos=tuple(parse_qos(metadata.get("offered_qos_profiles", ""))),
            )
        total = sum(counts.values())
        return BagInfo(
            path=self.path,
            storage=StorageFormat.MCAP,
            closed=False,
            message_count=total,
            start_ns=first if total else 0,
            end_ns=last,
            topics=topics,
        )

    def messages(self, topics: Collection[str] | None = None) -> Iterator[RawMessage]:
        """Messages on ``topics`` (all if None), in receive-time order.

        Raises
        ------
        BagError
            A requested topic is not in the bag, or the storage cannot be read.

        """
        wanted = set(self.info.topics if topics is None else topics)
        if missing := wanted - set(self.info.topics):
            known = ", ".join(sorted(self.info.topics)) or "none"
            msg = f"bag {self.path}: no topic {', '.join(sorted(missing))} (topics: {known})"
            raise BagError(msg)
        if self._scan_file is not None:
            scan = self._scan(self._scan_file)
            for channel_id, log_time, view in scan.messages():
                topic = scan.channels[channel_id][0]
                if topic in wanted:
                    yield RawMessage(topic, log_time, bytes(view))
            return
        if self._reader is None:  # pragma: no cover - _open sets one of the two
            msg = f"bag {self.path}: reader is closed"
            raise BagError(msg)
        connections = [c for c in self._reader.connections if c.topic in wanted]
        if not connections:
            return
        try:
            for connection, timestamp, data in self._reader.messages(connections):
                yield RawMessage(connection.topic, timestamp, data)
        except ReaderError as exc:
            msg = f"bag {self.path}: cannot read messages: {exc}"
            raise BagError(msg) from exc

    def close(self) -> None:
        """Release the files."""
        self._stack.close()

    def __enter__(self) -> Self:
        """Use as a context manager."""
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc_value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        """Release the files."""
        self.close()


RECOVERED_FROM_KEY = "recovered_from"


def recover_bag(path: Path | str, output: Path | str | None = None) -> Path:
    """Write what a bag that was never closed holds into a new, closed bag.

    Parameters
    ----------
    path : pathlib.Path or str
        The unclosed bag (left untouched).
    output : pathlib.Path or str, optional
        New bag directory; default ``<path>_recovered``.

    Returns
    -------
    pathlib.Path
        The new bag, same storage format, with ``custom_data[recovered_from]``.

    Raises
    ------
    BagError
        ``path`` is closed already, unreadable, or ``output`` cannot be written.

    """
    source = Path(path)
    target = Path(output) if output is not None else source.with_name(f"{source.name}_recovered")
    with BagReader(source) as reader:
        if reader.info.closed:
            msg = f"bag {source}: closed already; nothing to recover"
            raise BagError(msg)
        with BagWriter(target, storage=reader.info.storage) as writer:
            for topic in reader.info.topics.values():
                writer.add_topic(
                    topic.topic,
                    topic.msgtype,
                    offered_qos=topic.offered_qos,
                    type_hash=topic.type_hash or None,
                )
            for message in reader.messages():
                writer.write(message.topic, message.log_time_ns, message.data)
            writer.set_custom_data(RECOVERED_FROM_KEY, str(source))
    return target
