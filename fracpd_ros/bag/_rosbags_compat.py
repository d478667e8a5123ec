"""Every use of ``rosbags`` internals, in one place, so that an upgrade is checked here.

Written against ``rosbags`` :data:`ROSBAGS_VERSION`. ``test/bag/test_rosbags_compat.py``
fails on any other version, and checks that each internal named below still has the
shape used here. The rest of the package uses rosbags' documented API only (the
``Reader``, ``Writer``, enums and errors of ``rosbags.rosbag2``, their public methods
and properties, and the types of ``rosbags.interfaces``).

Overrides, with the internals each one uses and why it exists (what rosbag2 Jazzy
does that plain ``rosbags`` does not):

:class:`JazzyWriter` (subclass of ``rosbags.rosbag2.Writer``)
    ``STORAGE_PLUGINS`` (class attribute): the only way to make the writer use the
    two storages below. :meth:`~JazzyWriter.flush` reaches the open storage through
    ``Writer.storage``: rosbags has no flush. :meth:`~JazzyWriter.message_count`
    reads ``Writer.counts``, which rosbags keeps for metadata.yaml and does not
    expose. :meth:`~JazzyWriter.close` rewrites the ``ros_distro: rosbags`` line
    rosbags writes to ``Writer.metapath`` (metadata.yaml): rosbag2 Jazzy records
    its distribution, ``jazzy``, the one whose message definitions the bag holds.
:class:`JazzyMcapStorage` (subclass of ``rosbags.rosbag2.storage_mcap.McapWriter``)
    ``add_connection`` builds the channel itself (``storage_mcap.Channel``,
    ``write_string``, ``write_channel`` into ``chunk.bio``; appends to ``channels``,
    sets ``channel_stats``), to write ``topic_type_hash`` next to
    ``offered_qos_profiles`` in the channel metadata, as rosbag2's MCAP plugin
    writes and reads them; rosbags writes the QoS only. ``flush`` closes the pending
    chunk (``chunk.msgs``, ``close_chunk``) and flushes the file (``bio``): rosbags
    writes a chunk only at 1 MiB or at close, so a killed writer would lose up to
    1 MiB, while the recorder promises to lose at most one flush interval.
    ``close(version, metadata)`` passes the ``rosbag2`` metadata record with
    ``ros_distro: jazzy``.
:class:`JazzySqlite3Storage` (subclass of ``rosbags.rosbag2.storage_sqlite3.Sqlite3Writer``)
    ``__init__(path, compression)`` sets the ``schema`` table's ``ros_distro`` to
    ``jazzy`` (through ``cursor`` and ``conn``), as rosbag2 Jazzy writes it; rosbags
    writes ``rosbags``. ``flush`` commits (``conn``): rosbags commits only at close,
    so a killed writer would lose every message. ``close(version, metadata)``
    stores the metadata YAML with ``ros_distro: jazzy``.
:func:`custom_data`
    Reads ``Reader.storage.metadata.custom``: rosbag2's reader exposes metadata.yaml's
    ``custom_data``, rosbags' Reader parses it but has no public property for it.
:func:`qos_profiles`
    Calls ``rosbags.rosbag2.metadata.parse_qos`` on the ``offered_qos_profiles``
    YAML of an MCAP channel: a bag that was never closed is read without rosbags'
    Reader, the only public way rosbags parses QoS.
"""

from __future__ import annotations

import importlib.metadata
import re
import warnings
from io import BytesIO
from typing import TYPE_CHECKING, Final, Protocol, cast

from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.rosbag2.metadata import parse_qos
from rosbags.rosbag2.storage_mcap import Channel, McapWriter, write_channel, write_string
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer

from fracpd_ros.bag.errors import BagError

if TYPE_CHECKING:
    from pathlib import Path

    from rosbags.interfaces import Connection, ConnectionExtRosbag2, Qos
    from rosbags.rosbag2 import CompressionMode, Reader

ROSBAGS_VERSION: Final = "0.11.9"
"""The rosbags release whose internals the overrides here were written against."""
ROS_DISTRO: Final = "jazzy"
"""The distribution recorded in the bags, whose message definitions they hold."""

ROSBAGS_DISTRO_LINE: Final = re.compile(r"^(\s*ros_distro: )rosbags$", re.MULTILINE)
"""The ``ros_distro`` line rosbags writes into the metadata YAML."""


def _jazzy_distro(metadata_yaml: str) -> str:
    """``metadata_yaml`` with the ``ros_distro`` value ``rosbags`` writes replaced by Jazzy's."""
    text, count = ROSBAGS_DISTRO_LINE.subn(rf"\g<1>{ROS_DISTRO}", metadata_yaml)
    if count != 1:
        msg = (
            "rosbags wrote no 'ros_distro: rosbags' line; the installed rosbags is not "
            f"{ROSBAGS_VERSION}, re-check fracpd_ros/bag/_rosbags_compat.py"
        )
        raise BagError(msg)
    return text


class JazzyMcapStorage(McapWriter):
    """``rosbags``' MCAP storage with a flush and rosbag2's ``topic_type_hash`` channel key."""

    def add_connection(self, connection: Connection, offered_qos_profiles: str) -> None:
        """Write the channel of ``connection`` with its QoS profiles and RIHS01 type hash."""
        metadata = BytesIO()
        for key, value in (
            ("offered_qos_profiles", offered_qos_profiles),
            ("topic_type_hash", connection.digest),
        ):
            write_string(metadata, key)
            write_string(metadata, value)
        ext = cast("ConnectionExtRosbag2", connection.ext)
        channel = Channel(
            connection.id,
            connection.msgtype,
            connection.topic,
            ext.serialization_format,
            metadata.getvalue(),
        )
        self.channels.append(channel)
        self.channel_stats[connection.id] = 0
        write_channel(self.chunk.bio, channel, self.schemas)

    def flush(self) -> None:
        """Write the pending chunk (if it holds messages) and hand the file buffer to the OS."""
        if self.chunk.msgs:
            self.close_chunk()
        self.bio.flush()

    def close(self, version: int, metadata: str) -> None:
        """Close as rosbags does, with Jazzy's ``ros_distro`` in the ``rosbag2`` record."""
        super().close(version, _jazzy_distro(metadata))


class JazzySqlite3Storage(Sqlite3Writer):
    """``rosbags``' sqlite3 storage with a flush (a commit) and Jazzy's ``ros_distro``."""

    def __init__(self, path: Path, compression: CompressionMode) -> None:
        super().__init__(path, compression)
        self.cursor.execute("UPDATE schema SET ros_distro = ?", (ROS_DISTRO,))
        self.conn.commit()

    def flush(self) -> None:
        """Commit the messages written since the last flush."""
        self.conn.commit()

    def close(self, version: int, metadata: str) -> None:
        """Close as rosbags does, with Jazzy's ``ros_distro`` in the metadata table."""
        super().close(version, _jazzy_distro(metadata))


class _Flushable(Protocol):
    def flush(self) -> None: ...


def untested_rosbags() -> str | None:
    """The installed rosbags version if it is not :data:`ROSBAGS_VERSION`, else None."""
    installed = importlib.metadata.version("rosbags")
    return None if installed == ROSBAGS_VERSION else installed


class JazzyWriter(Writer):
    """``rosbags``' Writer with the storages above, a flush and Jazzy's ``ros_distro``.

    Warns once (``RuntimeWarning``) when the installed rosbags is not the one the
    overrides were checked against: setup.py admits the 0.11 series.
    """

    STORAGE_PLUGINS = {  # noqa: RUF012 - overrides rosbags' class attribute of the same shape
        StoragePlugin.SQLITE3: JazzySqlite3Storage,
        StoragePlugin.MCAP: JazzyMcapStorage,
    }

    def open(self) -> None:
        """Open the bag for writing (see ``rosbags.rosbag2.Writer.open``)."""
        if (installed := untested_rosbags()) is not None:
            warnings.warn(
                f"rosbags {installed} is installed; fracpd_ros' bag writer overrides rosbags "
                f"internals checked against {ROSBAGS_VERSION} "
                "(fracpd_ros/bag/_rosbags_compat.py)",
                RuntimeWarning,
                stacklevel=2,
            )
        super().open()

    def flush(self) -> None:
        """Hand every message written so far to the operating system.

        Raises
        ------
        rosbags.rosbag2.WriterError
            The bag is not open.

        """
        if self.storage is None:
            msg = f"bag {self.path} is not open"
            raise WriterError(msg)
        cast("_Flushable", self.storage).flush()

    def message_count(self, connection: Connection) -> int:
        """Messages written on ``connection`` so far."""
        return self.counts[connection.id]

    def close(self) -> None:
        """Close as rosbags does, then give metadata.yaml Jazzy's ``ros_distro``."""
        super().close()
        staged = self.metapath.with_suffix(".yaml.tmp")
        staged.write_text(_jazzy_distro(self.metapath.read_text("utf-8")), "utf-8")
        staged.replace(self.metapath)


def custom_data(reader: Reader) -> dict[str, str]:
    """metadata.yaml ``custom_data`` of the bag an open ``reader`` reads (empty if none)."""
    return dict(reader.storage.metadata.custom or {})


def qos_profiles(offered_qos_profiles: str) -> tuple[Qos, ...]:
    """QoS profiles from the ``offered_qos_profiles`` YAML of an MCAP channel ('' for none).

    Raises
    ------
    rosbags.rosbag2.ReaderError
        The text is not YAML.

    """
    return tuple(parse_qos(offered_qos_profiles))
