"""Reading rosbag2 bags, including bags whose writer was killed before closing them.

A closed bag (it has ``metadata.yaml``) is read with ``rosbags``' Reader, also
when rosbag2 split it into several storage files, compressed those files
(``--compression-mode file``), its messages, or its MCAP chunks. A bag that was
never closed (writer killed, power cut, disk full) has no metadata.yaml, and its
last storage file no index:

- MCAP: no summary and no footer, so ``rosbags``' Reader and ``mcap``'s seeking
  reader reject it ("File end magic is invalid"). ``mcap``'s ``StreamReader``
  reads the records in file order, through the file one record (or chunk, zstd
  and lz4 chunks decompressed) at a time, up to where the file was cut: every
  record before the cut is complete, so every flushed chunk is read.
- sqlite3: the database holds every committed flush; a transaction cut by the
  kill is rolled back (on a private copy, so the original stays as it was).

Such a bag may hold several storage files, which rosbag2 names
``<name>_<index>.mcap`` (or ``.db3``) as it splits the bag, and, under file
compression, compresses to ``<name>_<index>.mcap.zstd`` once closed: each is
read in split-index order.

:func:`recover_bag` writes such a bag out again as a closed, indexed bag.
"""

from __future__ import annotations

import contextlib
import re
import shutil
import sqlite3
import struct
import sys
import tempfile
from contextlib import ExitStack
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import IO, TYPE_CHECKING, Final, NamedTuple, Protocol, Self, cast

from mcap.exceptions import EndOfFile, InvalidMagic, McapError
from mcap.records import Channel, Chunk, DataEnd, Header, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from rosbags.rosbag2 import Reader, ReaderError
from zstandard import ZstdError

from fracpd_ros.bag._rosbags_compat import custom_data, qos_profiles
from fracpd_ros.bag.errors import BagError
from fracpd_ros.bag.writer import BagWriter, StorageFormat

if sys.version_info >= (3, 14):
    from compression import zstd
else:
    from backports import zstd

if TYPE_CHECKING:
    from collections.abc import Collection, Iterator, Sequence
    from types import TracebackType

    from mcap.records import McapRecord
    from rosbags.interfaces import Connection, ConnectionExtRosbag2, Qos

_COMPRESSED_SUFFIX: Final = ".zstd"
"""Name suffix rosbag2 gives a storage file it compressed (zstd, its one file compression)."""
_STORAGE_NAME: Final = re.compile(
    r".+?(?:_(?P<index>\d+))?"
    rf"(?P<suffix>{'|'.join(re.escape(f.suffix) for f in StorageFormat)})"
    rf"(?P<compressed>{re.escape(_COMPRESSED_SUFFIX)})?"
)
_SQLITE_COMPANIONS: Final = ("", "-journal", "-wal")
"""Name suffixes of a sqlite3 database file, its rollback journal and its write-ahead log."""
_CHUNK_COMPRESSIONS: Final = ("", "lz4", "zstd")
"""Chunk compressions mcap decompresses (it would read the bytes of any other as records)."""
_DAMAGE_ERRORS: Final = (
    McapError,
    ValueError,
    RuntimeError,
    struct.error,
    ZstdError,
    zstd.ZstdError,
)
"""What mcap, lz4 (RuntimeError) and zstd raise on damaged (not cut) data."""
_ZSTD_FILE_ERRORS: Final = (EOFError, zstd.ZstdError)
"""What reading a compressed storage file raises when it is cut or damaged."""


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


class _StorageFile(NamedTuple):
    """A storage file of a bag directory, as its name describes it."""

    path: Path
    storage: StorageFormat
    split_index: int | None  # None: not named <name>_<index>
    compressed: bool  # rosbag2 file compression


def _storage_files(bag: Path) -> list[_StorageFile]:
    formats = {f.suffix: f for f in StorageFormat}
    files = []
    for path in sorted(bag.iterdir()):
        if path.is_file() and (match := _STORAGE_NAME.fullmatch(path.name)):
            index = match["index"]
            files.append(
                _StorageFile(
                    path,
                    formats[match["suffix"]],
                    None if index is None else int(index),
                    match["compressed"] is not None,
                )
            )
    return files


def _names(files: Collection[_StorageFile]) -> str:
    return ", ".join(f.path.name for f in files)


def _storage_format(bag: Path, files: Collection[_StorageFile]) -> StorageFormat:
    formats = {f.storage for f in files}
    if len(formats) == 1:
        return formats.pop()
    if formats:
        msg = f"bag {bag}: storage files of mixed formats ({_names(files)}); a bag has one"
    else:
        suffixes = " or ".join(f.suffix for f in StorageFormat)
        msg = f"bag {bag}: expected one {suffixes} storage file, found none"
    raise BagError(msg)


def _split_order(bag: Path, files: list[_StorageFile]) -> list[_StorageFile]:
    """The storage files of a bag that was not closed, in the order rosbag2 wrote them."""
    if len(files) == 1:
        return files
    by_index: dict[int, list[_StorageFile]] = {}
    for file in files:
        if file.split_index is None:
            msg = (
                f"bag {bag}: cannot order its storage files {_names(files)}: {file.path.name} "
                "has no split index (rosbag2 names them <name>_<index>, from 0)"
            )
            raise BagError(msg)
        by_index.setdefault(file.split_index, []).append(file)
    ordered = []
    for index in sorted(by_index):
        # rosbag2 compresses a split file once closed, then deletes it: killed in
        # between, both are there, and the uncompressed one is complete.
        chosen = [f for f in by_index[index] if not f.compressed] or by_index[index]
        if len(chosen) > 1:
            msg = (
                f"bag {bag}: split index {index} names {_names(chosen)}; cannot tell which to read"
            )
            raise BagError(msg)
        ordered.extend(chosen)
    return ordered


def _topic_info(connection: Connection) -> TopicInfo:
    ext = cast("ConnectionExtRosbag2", connection.ext)  # rosbag2 bags only
    return TopicInfo(
        connection.topic,
        connection.msgtype,
        connection.msgcount,
        connection.digest,
        tuple(ext.offered_qos_profiles),
    )


def _add_topic(bag: Path, topics: dict[str, TopicInfo], topic: TopicInfo, source: str) -> None:
    """Add ``topic`` (found in ``source``) to ``topics``, or its messages to the known one."""
    known = topics.get(topic.topic)
    if known is None:
        topics[topic.topic] = topic
    elif known.msgtype != topic.msgtype:
        msg = (
            f"bag {bag}: topic {topic.topic} is {known.msgtype}, but {topic.msgtype} in "
            f"{source}; a topic has one type"
        )
        raise BagError(msg)
    else:
        count = known.message_count + topic.message_count
        topics[topic.topic] = replace(known, message_count=count)


class _Readable(Protocol):
    def read(self, size: int, /) -> bytes: ...


class _WholeReads:
    """A binary file whose reads return every byte asked for, or raise ``EndOfFile``.

    mcap's reader unpacks fixed-size fields from what it reads: in a file cut by
    a kill, a short read would surface as a struct or decoding error instead.
    """

    def __init__(self, stream: _Readable) -> None:
        self._stream = stream

    def read(self, size: int) -> bytes:
        """The next ``size`` bytes.

        Raises
        ------
        mcap.exceptions.EndOfFile
            The file ends first.

        """
        data = self._stream.read(size)
        if len(data) < size:
            raise EndOfFile
        return data


class _McapSalvage:
    """The MCAP storage files of a bag that was never closed, each read up to where it was cut.

    Parameters
    ----------
    bag : pathlib.Path
        Bag directory (named in errors).
    files : collections.abc.Sequence of _StorageFile
        Its storage files, in split order.

    """

    def __init__(self, bag: Path, files: Sequence[_StorageFile]) -> None:
        self.bag = bag
        self.files = tuple(files)
        self.topics: dict[str, TopicInfo] = {}
        """Topics as their channels define them (message count 0), filled by :meth:`messages`."""
        self.readable: set[Path] = set()
        """Files whose MCAP header is complete, filled by :meth:`messages`."""

    def messages(self) -> Iterator[RawMessage]:
        """Every complete message, in file order.

        Raises
        ------
        BagError
            A file is not MCAP, is damaged, or uses a chunk compression mcap does not read.

        """
        for file in self.files:
            msgtypes: dict[int, str] = {}  # schema id to message type: ids are per file
            topics: dict[int, str] = {}  # channel id to topic
            for record in self._records(file):
                if isinstance(record, Header):
                    self.readable.add(file.path)
                elif isinstance(record, Schema):
                    msgtypes[record.id] = record.name
                elif isinstance(record, Channel):
                    topics[record.id] = self._define(file.path.name, record, msgtypes)
                elif isinstance(record, Message):
                    topic = topics.get(record.channel_id)
                    if topic is None:
                        msg = (
                            f"bag {self.bag}: {file.path.name} holds a message on channel "
                            f"{record.channel_id}, which it does not define before"
                        )
                        raise BagError(msg)
                    yield RawMessage(topic, record.log_time, record.data)

    def _define(self, name: str, channel: Channel, msgtypes: dict[int, str]) -> str:
        msgtype = msgtypes.get(channel.schema_id)
        if msgtype is None:
            msg = (
                f"bag {self.bag}: {name}: channel {channel.id} ({channel.topic}) has schema "
                f"{channel.schema_id}, which the file does not define before it"
            )
            raise BagError(msg)
        try:
            offered_qos = qos_profiles(channel.metadata.get("offered_qos_profiles", ""))
        except ReaderError as exc:
            msg = f"bag {self.bag}: {name}: channel {channel.id} ({channel.topic}): {exc}"
            raise BagError(msg) from exc
        type_hash = channel.metadata.get("topic_type_hash", "")
        topic = TopicInfo(channel.topic, msgtype, 0, type_hash, offered_qos)
        _add_topic(self.bag, self.topics, topic, name)
        return channel.topic

    def _records(self, file: _StorageFile) -> Iterator[McapRecord]:
        """Records of ``file``, those of its chunks in their place, up to its data end or cut."""
        name = file.path.name
        try:
            with zstd.open(file.path, "rb") if file.compressed else file.path.open("rb") as stream:
                reader = StreamReader(cast("IO[bytes]", _WholeReads(stream)), emit_chunks=True)
                for record in reader.records:
                    if isinstance(record, DataEnd):
                        return  # the summary after it repeats definitions, holds no message
                    if isinstance(record, Chunk):
                        yield from self._chunk_records(name, record)
                    else:
                        yield record
        except (EndOfFile, EOFError):
            return  # cut by the kill: every record before the cut is complete
        except InvalidMagic as exc:
            msg = f"bag {self.bag}: {name} is not an MCAP file (bad magic)"
            raise BagError(msg) from exc
        except OSError as exc:
            msg = f"bag {self.bag}: cannot read {name}: {exc.strerror}"
            raise BagError(msg) from exc
        except _DAMAGE_ERRORS as exc:
            msg = f"bag {self.bag}: {name} is damaged: {exc}"
            raise BagError(msg) from exc

    def _chunk_records(self, name: str, chunk: Chunk) -> list[McapRecord]:
        if chunk.compression not in _CHUNK_COMPRESSIONS:
            msg = (
                f"bag {self.bag}: {name} holds a chunk compressed with "
                f"{chunk.compression!r}; mcap reads uncompressed, lz4 and zstd chunks"
            )
            raise BagError(msg)
        try:
            return breakup_chunk(chunk, validate_crc=True)
        except _DAMAGE_ERRORS as exc:  # the chunk is whole, so this is damage, not a cut
            msg = f"bag {self.bag}: {name} holds a damaged chunk: {exc}"
            raise BagError(msg) from exc


class BagReader:
    """Read a bag directory, closed or not (see the module notes).

    Use as a context manager; :attr:`info` describes the bag and
    :meth:`messages` yields its messages in receive-time order (for a bag that
    was not closed, in file order, storage files in split order: the order
    they were written in, which is receive order for the recorder).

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
        self._readers: list[Reader] = []
        self._salvage: _McapSalvage | None = None
        try:
            self.info = self._open()
        except BaseException:
            self._stack.close()
            raise

    def _open(self) -> BagInfo:
        files = _storage_files(self.path)
        storage = _storage_format(self.path, files)
        if (self.path / "metadata.yaml").is_file():
            return self._open_with_rosbags(storage, [self.path], closed=True)
        ordered = _split_order(self.path, files)
        if storage is StorageFormat.MCAP:
            self._salvage = _McapSalvage(self.path, ordered)
            return self._salvage_info(self._salvage)
        scratch = Path(self._stack.enter_context(tempfile.TemporaryDirectory()))
        copies = [self._rolled_back_copy(database, scratch) for database in ordered]
        return self._open_with_rosbags(storage, copies, closed=False)

    def _open_with_rosbags(
        self, storage: StorageFormat, sources: list[Path], *, closed: bool
    ) -> BagInfo:
        """Open ``sources`` (the bag directory, or storage files in order) with rosbags."""
        for source in sources:
            try:
                reader = Reader(source)
                reader.open()
            except (ReaderError, OSError, *_ZSTD_FILE_ERRORS) as exc:
                msg = f"bag {self.path}: cannot read: {exc}"
                raise BagError(msg) from exc
            self._stack.callback(reader.close)
            self._readers.append(reader)
        topics: dict[str, TopicInfo] = {}
        for source, reader in zip(sources, self._readers, strict=True):
            for connection in reader.connections:
                _add_topic(self.path, topics, _topic_info(connection), source.name)
        counted = [r for r in self._readers if r.message_count]
        return BagInfo(
            path=self.path,
            storage=storage,
            closed=closed,
            message_count=sum(r.message_count for r in counted),
            start_ns=min((r.start_time for r in counted), default=0),
            end_ns=max((r.end_time - 1 for r in counted), default=0),
            topics=topics,
            custom_data=custom_data(self._readers[0]) if closed else {},
            ros_distro=(self._readers[0].ros_distro or "") if closed else "",
        )

    def _rolled_back_copy(self, database: _StorageFile, scratch: Path) -> Path:
        """Copy in ``scratch`` of an unclosed sqlite3 storage file, cut transaction rolled back."""
        name = database.path.name
        copy = scratch / name.removesuffix(_COMPRESSED_SUFFIX)
        try:
            if database.compressed:  # closed by rosbag2 before it compressed it: no journal
                with zstd.open(database.path, "rb") as source, copy.open("wb") as target:
                    shutil.copyfileobj(source, target)
            else:
                for companion in _SQLITE_COMPANIONS:
                    source_path = database.path.with_name(name + companion)
                    if source_path.exists():
                        shutil.copy2(source_path, scratch / source_path.name)
            # Reading rolls a hot journal back (rosbags opens databases immutable: it would not).
            with contextlib.closing(sqlite3.connect(copy)) as connection:
                connection.execute("SELECT count(*) FROM messages").fetchone()
        except (OSError, *_ZSTD_FILE_ERRORS) as exc:
            msg = f"bag {self.path}: cannot copy {name}: {exc}"
        except sqlite3.Error as exc:
            msg = f"bag {self.path}: sqlite3 storage {name} is unreadable: {exc}"
        else:
            return copy
        raise BagError(msg)

    def _salvage_info(self, salvage: _McapSalvage) -> BagInfo:
        counts: dict[str, int] = {}
        first, last = 2**63 - 1, 0
        for message in salvage.messages():
            counts[message.topic] = counts.get(message.topic, 0) + 1
            first, last = min(first, message.log_time_ns), max(last, message.log_time_ns)
        if not salvage.readable:
            sizes = ", ".join(
                f"{f.path.name} ({f.path.stat().st_size} bytes)" for f in salvage.files
            )
            msg = (
                f"bag {self.path}: nothing readable: its storage files end within their MCAP "
                f"header ({sizes}), as when the writer is killed before its first flush"
            )
            raise BagError(msg)
        total = sum(counts.values())
        return BagInfo(
            path=self.path,
            storage=StorageFormat.MCAP,
            closed=False,
            message_count=total,
            start_ns=first if total else 0,
            end_ns=last,
            topics={
                name: replace(topic, message_count=counts.get(name, 0))
                for name, topic in salvage.topics.items()
            },
        )

    def messages(self, topics: Collection[str] | None = None) -> Iterator[RawMessage]:
        """Messages on ``topics`` (all if None), in receive-time order (see the class notes).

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
        if self._salvage is not None:
            yield from (m for m in self._salvage.messages() if m.topic in wanted)
        for reader in self._readers:
            connections = [c for c in reader.connections if c.topic in wanted]
            if not connections:
                continue  # rosbags would read every connection
            try:
                for connection, timestamp, data in reader.messages(connections):
                    yield RawMessage(connection.topic, timestamp, data)
            except (ReaderError, zstd.ZstdError) as exc:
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
