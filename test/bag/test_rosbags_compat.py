"""Fail loudly when ``rosbags`` changes under the overrides of ``fracpd_ros.bag._rosbags_compat``.

On a rosbags upgrade, the version test fails first; the others say which internal
changed its shape, and which override uses it.
"""

from __future__ import annotations

import inspect
import sqlite3
from importlib.metadata import version
from io import BytesIO
from types import ModuleType
from typing import TYPE_CHECKING

import pytest
from rosbags.interfaces import Qos
from rosbags.rosbag2 import (
    CompressionMode,
    Reader,
    StoragePlugin,
    Writer,
    WriterError,
    storage_mcap,
)
from rosbags.rosbag2 import metadata as rosbags_metadata
from rosbags.rosbag2.metadata import ReaderMetadata
from rosbags.rosbag2.storage_mcap import Channel, McapWriter, PendingChunk
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer

from fracpd_ros.bag import BagWriter, jazzy_typestore
from fracpd_ros.bag._rosbags_compat import (
    ROSBAGS_DISTRO_LINE,
    ROSBAGS_VERSION,
    JazzyWriter,
    custom_data,
    qos_profiles,
)

if TYPE_CHECKING:
    from pathlib import Path

COMPAT = "fracpd_ros/bag/_rosbags_compat.py"


def test_installed_rosbags_is_the_version_the_overrides_were_written_against() -> None:
    installed = version("rosbags")
    assert installed == ROSBAGS_VERSION, (
        f"rosbags {installed} is installed, but {COMPAT} was written against rosbags "
        f"{ROSBAGS_VERSION}: re-check each override listed in its module docstring against "
        "the new rosbags sources (the other tests in this file name the internals that "
        f"changed shape), then set ROSBAGS_VERSION = {installed!r}"
    )


SIGNATURES: list[tuple[ModuleType | type, str, tuple[str, ...], str]] = [
    (McapWriter, "__init__", ("self", "path", "compression"), "Writer.open, building a storage"),
    (Sqlite3Writer, "__init__", ("self", "path", "compression"), "JazzySqlite3Storage.__init__"),
    (
        McapWriter,
        "add_connection",
        ("self", "connection", "offered_qos_profiles"),
        "JazzyMcapStorage.add_connection",
    ),
    (McapWriter, "close_chunk", ("self",), "JazzyMcapStorage.flush"),
    (McapWriter, "close", ("self", "version", "metadata"), "JazzyMcapStorage.close"),
    (Sqlite3Writer, "close", ("self", "version", "metadata"), "JazzySqlite3Storage.close"),
    (Writer, "close", ("self",), "JazzyWriter.close"),
    (storage_mcap, "write_channel", ("bio", "channel", "schemas"), "JazzyMcapStorage"),
    (storage_mcap, "write_string", ("bio", "string"), "JazzyMcapStorage.add_connection"),
    (rosbags_metadata, "parse_qos", ("dcts",), "qos_profiles"),
]


def qualified(owner: ModuleType | type, name: str) -> str:
    """Where ``owner.name`` is defined, e.g. ``rosbags.rosbag2.storage_mcap.McapWriter.close``."""
    if isinstance(owner, ModuleType):
        return f"{owner.__name__}.{name}"
    return f"{owner.__module__}.{owner.__qualname__}.{name}"


@pytest.mark.parametrize(
    ("owner", "name", "parameters", "user"),
    SIGNATURES,
    ids=[qualified(o, n).removeprefix("rosbags.rosbag2.") for o, n, _, _ in SIGNATURES],
)
def test_internals_the_overrides_call_keep_their_signatures(
    owner: ModuleType | type, name: str, parameters: tuple[str, ...], user: str
) -> None:
    function = getattr(owner, name, None)
    assert callable(function), (
        f"rosbags' {qualified(owner, name)} is gone; {user} ({COMPAT}) uses it"
    )
    found = tuple(inspect.signature(function).parameters)
    assert found == parameters, (
        f"rosbags' {qualified(owner, name)} now takes {found}, not {parameters}; {user} "
        f"({COMPAT}) calls or overrides it"
    )


def test_internal_records_keep_their_fields() -> None:
    assert Channel._fields == ("id", "schema", "topic", "message_encoding", "metadata"), (
        f"rosbags' storage_mcap.Channel fields changed; JazzyMcapStorage.add_connection ({COMPAT})"
        " builds one positionally"
    )
    assert "custom" in ReaderMetadata._fields, (
        f"rosbags' ReaderMetadata has no 'custom' field; custom_data ({COMPAT}) reads it"
    )


def test_writer_storage_plugins_are_the_two_the_override_replaces() -> None:
    assert dict(Writer.STORAGE_PLUGINS) == {
        StoragePlugin.SQLITE3: Sqlite3Writer,
        StoragePlugin.MCAP: McapWriter,
    }, f"rosbags' Writer.STORAGE_PLUGINS changed; JazzyWriter ({COMPAT}) replaces each entry"
    assert set(JazzyWriter.STORAGE_PLUGINS) == set(Writer.STORAGE_PLUGINS)


def attribute_types(instance: object, expected: dict[str, type]) -> dict[str, str]:
    """Attributes of ``instance`` missing or not of the ``expected`` type, with what they are."""
    found = {name: getattr(instance, name, None) for name in expected}
    return {
        name: type(value).__name__
        for name, value in found.items()
        if not isinstance(value, expected[name])
    }


def test_mcap_storage_has_the_attributes_the_override_uses(tmp_path: Path) -> None:
    (tmp_path / "bag").mkdir()
    storage = McapWriter(tmp_path / "bag", CompressionMode.NONE)
    try:
        wrong = attribute_types(
            storage,
            {"channels": list, "channel_stats": dict, "schemas": list, "chunk": PendingChunk},
        )
        wrong |= attribute_types(storage.chunk, {"bio": BytesIO, "msgs": dict})
        wrong |= {name: "missing" for name in ("flush",) if not hasattr(storage.bio, name)}
    finally:
        storage.abort()
    assert not wrong, (
        f"rosbags' McapWriter changed {wrong}; JazzyMcapStorage ({COMPAT}) uses channels, "
        "channel_stats, schemas, chunk.bio, chunk.msgs and bio.flush"
    )


def test_sqlite3_storage_has_the_connection_and_table_the_override_uses(tmp_path: Path) -> None:
    (tmp_path / "bag").mkdir()
    storage = Sqlite3Writer(tmp_path / "bag", CompressionMode.NONE)
    try:
        wrong = attribute_types(storage, {"conn": sqlite3.Connection, "cursor": sqlite3.Cursor})
        columns = [row[1] for row in storage.conn.execute("PRAGMA table_info(schema)")]
    finally:
        storage.abort()
    assert not wrong, f"rosbags' Sqlite3Writer changed {wrong}; JazzySqlite3Storage uses them"
    assert "ros_distro" in columns, (
        f"rosbags' sqlite3 schema table has no ros_distro column ({columns}); "
        f"JazzySqlite3Storage ({COMPAT}) sets it"
    )


@pytest.mark.parametrize("plugin", list(StoragePlugin), ids=lambda p: p.name.lower())
def test_writer_and_reader_hold_what_jazzy_writer_and_custom_data_read(
    tmp_path: Path, plugin: StoragePlugin
) -> None:
    writer = Writer(tmp_path / "bag", version=9, storage_plugin=plugin)
    with writer:
        connection = writer.add_connection("/x", "std_msgs/msg/Empty", typestore=jazzy_typestore())
        writer.write(connection, 1, b"\x00\x01\x00\x00\x00")
        open_storage = writer.storage
        counts = getattr(writer, "counts", None)
        writer.set_custom_data("key", "value")
    assert open_storage is not None, (
        f"rosbags' Writer.storage is not the open storage; JazzyWriter.flush ({COMPAT}) uses it"
    )
    assert counts == {connection.id: 1}, (
        f"rosbags' Writer.counts is {counts!r}; JazzyWriter.message_count ({COMPAT}) reads "
        "counts[connection.id]"
    )
    metapath = getattr(writer, "metapath", None)
    assert metapath == tmp_path / "bag" / "metadata.yaml", (
        f"rosbags' Writer.metapath is {metapath!r}; JazzyWriter.close ({COMPAT}) rewrites it"
    )
    text = metapath.read_text()
    assert len(ROSBAGS_DISTRO_LINE.findall(text)) == 1, (
        "rosbags' metadata.yaml has no single 'ros_distro: rosbags' line; the ros_distro "
        f"patch ({COMPAT}) replaces it:\n{text}"
    )
    with Reader(tmp_path / "bag") as reader:
        metadata = getattr(getattr(reader, "storage", None), "metadata", None)
        assert isinstance(metadata, ReaderMetadata), (
            f"rosbags' Reader.storage.metadata is gone; custom_data ({COMPAT}) reads it"
        )
        assert custom_data(reader) == {"key": "value"}


def test_qos_profiles_parses_rosbag2_channel_qos() -> None:
    never = "{sec: 9223372036, nsec: 854775807}"
    text = (
        "- history: keep_last\n  depth: 7\n  reliability: best_effort\n  durability: volatile\n"
        f"  deadline: {never}\n  lifespan: {never}\n  liveliness: automatic\n"
        f"  liveliness_lease_duration: {never}\n  avoid_ros_namespace_conventions: false"
    )
    (qos,) = qos_profiles(text)
    assert isinstance(qos, Qos)
    assert (qos.history.name, qos.depth, qos.reliability.name) == ("KEEP_LAST", 7, "BEST_EFFORT")
    assert qos_profiles("") == ()


def test_jazzy_writer_refuses_to_flush_a_bag_that_is_not_open(tmp_path: Path) -> None:
    writer = JazzyWriter(tmp_path / "bag", version=9, storage_plugin=StoragePlugin.MCAP)
    with pytest.raises(WriterError, match=r"bag .*bag is not open"):
        writer.flush()


def test_a_writer_on_another_rosbags_warns(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(
        "importlib.metadata.version", lambda name: "0.11.99" if name == "rosbags" else "0"
    )
    with pytest.warns(RuntimeWarning, match=r"rosbags 0\.11\.99 is installed; .* 0\.11\.9"):
        BagWriter(tmp_path / "bag").close()
