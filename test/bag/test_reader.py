from __future__ import annotations

import subprocess
import sys
from typing import TYPE_CHECKING, Any

import pytest
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader, make_reader
from rosbags.rosbag2 import (
    CompressionFormat,
    CompressionMode,
    Reader,
    ReaderError,
    StoragePlugin,
    Writer,
)
from ruamel.yaml import YAML

from fracpd_ros.bag import (
    BagError,
    BagReader,
    BagWriter,
    StorageFormat,
    jazzy_typestore,
    recover_bag,
)

if sys.version_info >= (3, 14):
    from compression import zstd
else:
    from backports import zstd

if TYPE_CHECKING:
    from collections.abc import Callable
    from pathlib import Path

    Sample = tuple[str, str, int, bytes]

KILLED_WRITER = """
import os, signal, sys
from fracpd_ros.bag import BagWriter
storage, path, flushed, pending, first = sys.argv[1], sys.argv[2], *map(int, sys.argv[3:])
writer = BagWriter(path, storage=storage)
writer.add_topic("/x", "std_msgs/msg/Float64MultiArray")
data = bytes.fromhex(sys.stdin.read())
for k in range(first, first + flushed):
    writer.write("/x", k, data)
writer.flush()
for k in range(first + flushed, first + flushed + pending):
    writer.write("/x", k, data)
os.kill(os.getpid(), signal.SIGKILL)
"""
FLUSHED, PENDING = 700, 300
ARRAY = "std_msgs/msg/Float64MultiArray"


@pytest.fixture
def payload(float_array_cdr: Callable[[list[float], list[str] | None], bytes]) -> bytes:
    return float_array_cdr([1.0, 2.0], ["a", "b"])


def killed_bag(path: Path, storage: StorageFormat, payload: bytes, first: int = 0) -> Path:
    """A bag whose writer flushed 700 messages, accepted 300 more, and was SIGKILLed.

    The messages are received at ``first``, ``first + 1``, ... ns.
    """
    argv = [storage.value, str(path), str(FLUSHED), str(PENDING), str(first)]
    done = subprocess.run(
        [sys.executable, "-c", KILLED_WRITER, *argv],
        input=payload.hex(),
        text=True,
        check=False,
    )
    assert done.returncode == -9
    return path


@pytest.mark.parametrize("storage", list(StorageFormat))
def test_sigkilled_bag_is_readable_up_to_the_last_flush(
    tmp_path: Path, storage: StorageFormat, payload: bytes
) -> None:
    bag = killed_bag(tmp_path / "bag", storage, payload)
    assert not (bag / "metadata.yaml").exists()
    with pytest.raises(FileNotFoundError, match="metadata"):  # rosbags needs metadata.yaml
        Reader(bag)
    with BagReader(bag) as reader:
        assert not reader.info.closed
        assert reader.info.message_count == FLUSHED
        assert reader.info.custom_data == {}
        assert reader.info.topics["/x"].msgtype == "std_msgs/msg/Float64MultiArray"
        messages = list(reader.messages())
    assert [m.log_time_ns for m in messages] == list(range(FLUSHED))
    assert {m.data for m in messages} == {payload}


def test_what_other_readers_see_of_a_killed_mcap_bag(tmp_path: Path, payload: bytes) -> None:
    bag = killed_bag(tmp_path / "bag", StorageFormat.MCAP, payload)
    with pytest.raises(ReaderError, match="File end magic is invalid"):
        Reader(bag / "bag.mcap").open()
    seen = 0
    with (bag / "bag.mcap").open("rb") as stream, pytest.raises(EndOfFile):  # noqa: PT012
        for _, _, message in NonSeekingReader(stream).iter_messages(log_time_order=False):
            assert message.data == payload
            seen += 1
    assert seen == FLUSHED


@pytest.mark.parametrize("storage", list(StorageFormat))
def test_recover_bag_writes_a_closed_copy(
    tmp_path: Path, storage: StorageFormat, payload: bytes
) -> None:
    bag = killed_bag(tmp_path / "bag", storage, payload)
    before = {p.name: p.read_bytes() for p in bag.iterdir()}
    recovered = recover_bag(bag)
    assert recovered == tmp_path / "bag_recovered"
    assert {p.name: p.read_bytes() for p in bag.iterdir()} == before  # original untouched
    with Reader(recovered) as reader:
        assert reader.message_count == FLUSHED
        assert [t for _, t, _ in reader.messages()] == list(range(FLUSHED))
    with BagReader(recovered) as ours:
        assert ours.info.closed
        assert ours.info.custom_data == {"recovered_from": str(bag)}
    with pytest.raises(BagError, match="closed already; nothing to recover"):
        recover_bag(recovered)
    with pytest.raises(BagError, match="exists; a bag is never overwritten"):
        recover_bag(bag)


def test_a_cut_chunk_is_dropped_not_misread(tmp_path: Path, payload: bytes) -> None:
    bag = killed_bag(tmp_path / "bag", StorageFormat.MCAP, payload)
    storage = bag / "bag.mcap"
    content = storage.read_bytes()
    storage.write_bytes(content[:-100])  # cut in the message index after the chunk
    with BagReader(bag) as reader:
        assert reader.info.message_count == FLUSHED
    storage.write_bytes(content[: len(content) // 2])  # cut in the chunk itself
    with BagReader(bag) as reader:
        assert reader.info.message_count == 0
        assert list(reader.messages()) == []


def test_reader_errors_name_the_problem(tmp_path: Path, payload: bytes) -> None:
    with pytest.raises(BagError, match="no such directory"):
        BagReader(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match=r"expected one \.mcap or \.db3 storage file, found none"):
        BagReader(tmp_path / "empty")
    bag = killed_bag(tmp_path / "bag", StorageFormat.MCAP, payload)
    with BagReader(bag) as reader, pytest.raises(BagError, match=r"no topic /y \(topics: /x\)"):
        list(reader.messages(["/y"]))


CLOSED_PART = 200


@pytest.mark.parametrize("first_suffix", ["", ".zstd"], ids=["plain", "file_compressed"])
@pytest.mark.parametrize("storage", list(StorageFormat))
def test_unclosed_split_bag_is_read_file_by_file_and_recovered(
    tmp_path: Path, storage: StorageFormat, first_suffix: str, payload: bytes
) -> None:
    # rosbag2 closed split file 0 (and, under file compression, compressed it),
    # then was killed while writing file 1.
    bag = tmp_path / "split"
    bag.mkdir()
    with BagWriter(tmp_path / "part", storage=storage) as writer:
        writer.add_topic("/x", ARRAY)
        for k in range(CLOSED_PART):
            writer.write("/x", k, payload)
    first = bag / f"split_0{storage.suffix}"
    (tmp_path / "part" / f"part{storage.suffix}").rename(first)
    if first_suffix:
        with first.open("rb") as source, zstd.open(f"{first}{first_suffix}", "wb") as target:
            target.write(source.read())
        first.unlink()
    killed = killed_bag(tmp_path / "killed", storage, payload, first=CLOSED_PART)
    for file in killed.iterdir():  # the storage file, and sqlite3's journal
        file.rename(bag / file.name.replace("killed", "split_1"))
    total = CLOSED_PART + FLUSHED
    with BagReader(bag) as reader:
        assert not reader.info.closed
        assert reader.info.message_count == reader.info.topics["/x"].message_count == total
        assert (reader.info.start_ns, reader.info.end_ns) == (0, total - 1)
        assert [m.log_time_ns for m in reader.messages()] == list(range(total))
    with Reader(recover_bag(bag)) as recovered:
        assert [t for _, t, _ in recovered.messages()] == list(range(total))


def split_bag_metadata(parts: list[dict[str, Any]], names: list[str]) -> dict[str, Any]:
    """metadata.yaml of one bag whose split files hold what the bags of ``parts`` held."""
    starts = [p["starting_time"]["nanoseconds_since_epoch"] for p in parts]
    ends = [s + p["duration"]["nanoseconds"] for s, p in zip(starts, parts, strict=True)]
    topics = parts[0]["topics_with_message_count"]
    for part in parts[1:]:
        for topic, more in zip(topics, part["topics_with_message_count"], strict=True):
            topic["message_count"] += more["message_count"]
    files = [{**p["files"][0], "path": n} for p, n in zip(parts, names, strict=True)]
    return {
        **parts[0],
        "relative_file_paths": names,
        "files": files,
        "starting_time": {"nanoseconds_since_epoch": min(starts)},
        "duration": {"nanoseconds": max(ends) - min(starts)},
        "message_count": sum(p["message_count"] for p in parts),
        "topics_with_message_count": topics,
    }


@pytest.mark.parametrize("storage", list(StorageFormat))
def test_closed_split_bag_is_read_across_its_files(
    tmp_path: Path, storage: StorageFormat, sample_messages: Callable[[int], list[Sample]]
) -> None:
    rows = sample_messages(200)
    yaml = YAML(typ="safe")
    bag = tmp_path / "split"
    bag.mkdir()
    parts, names = [], []
    for index, part_rows in enumerate((rows[:150], rows[150:])):
        part = tmp_path / f"part{index}"
        with BagWriter(part, storage=storage) as writer:
            for topic, msgtype in dict.fromkeys((r[0], r[1]) for r in rows):
                writer.add_topic(topic, msgtype)
            for topic, _, stamp, data in part_rows:
                writer.write(topic, stamp, data)
            writer.set_custom_data("fracpd.law", "pd")
        parts.append(yaml.load(part / "metadata.yaml")["rosbag2_bagfile_information"])
        names.append(f"split_{index}{storage.suffix}")
        (part / f"{part.name}{storage.suffix}").rename(bag / names[-1])
    metadata = {"rosbag2_bagfile_information": split_bag_metadata(parts, names)}
    yaml.dump(metadata, bag / "metadata.yaml")
    with BagReader(bag) as reader:
        info = reader.info
        got = [(m.topic, m.log_time_ns, m.data) for m in reader.messages()]
    assert got == [(t, s, d) for t, _, s, d in rows]
    assert info.closed
    assert info.message_count == 400
    assert {t.topic: t.message_count for t in info.topics.values()} == {
        "/joint_states": 200,
        "/command": 200,
    }
    assert (info.start_ns, info.end_ns) == (0, 199_000_500)
    assert info.custom_data == {"fracpd.law": "pd"}
    if storage is StorageFormat.MCAP:  # each split file is a whole MCAP file
        for name, count in zip(names, (150, 250), strict=True):
            with (bag / name).open("rb") as stream:
                assert sum(1 for _ in make_reader(stream).iter_messages()) == count


COMPRESSED = [
    (StorageFormat.MCAP, CompressionMode.FILE),
    (StorageFormat.SQLITE3, CompressionMode.FILE),
    (StorageFormat.MCAP, CompressionMode.MESSAGE),
    (StorageFormat.SQLITE3, CompressionMode.MESSAGE),
    (StorageFormat.MCAP, CompressionMode.STORAGE),  # zstd-compressed chunks
]


def compressed_bag(
    path: Path, storage: StorageFormat, mode: CompressionMode, rows: list[Sample]
) -> None:
    """A closed bag written by ``rosbags`` with zstd compression in ``mode``."""
    writer = Writer(path, version=9, storage_plugin=StoragePlugin[storage.name])
    writer.set_compression(mode, CompressionFormat.ZSTD)
    with writer:
        connections = {
            topic: writer.add_connection(topic, msgtype, typestore=jazzy_typestore())
            for topic, msgtype in dict.fromkeys((r[0], r[1]) for r in rows)
        }
        for topic, _, stamp, data in rows:
            writer.write(connections[topic], stamp, data)


@pytest.mark.parametrize(
    ("storage", "mode"), COMPRESSED, ids=[f"{s.value}-{m.name.lower()}" for s, m in COMPRESSED]
)
def test_compressed_closed_bags_are_read(
    tmp_path: Path,
    storage: StorageFormat,
    mode: CompressionMode,
    sample_messages: Callable[[int], list[Sample]],
) -> None:
    rows = sample_messages(100)
    bag = tmp_path / "bag"
    compressed_bag(bag, storage, mode, rows)
    metadata = YAML(typ="safe").load(bag / "metadata.yaml")["rosbag2_bagfile_information"]
    storage_file = bag / f"bag{storage.suffix}"
    if mode is CompressionMode.FILE:
        assert metadata["compression_mode"] == "file"
        assert metadata["compression_format"] == "zstd"
        assert {p.name for p in bag.iterdir()} == {f"{storage_file.name}.zstd", "metadata.yaml"}
    elif mode is CompressionMode.MESSAGE:
        assert metadata["compression_mode"] == "message"
    else:
        with storage_file.open("rb") as stream:
            summary = make_reader(stream).get_summary()
        assert summary is not None
        assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
    with BagReader(bag) as reader:
        assert reader.info.closed
        assert reader.info.storage is storage
        assert reader.info.message_count == 200
        got = [(m.topic, m.log_time_ns, m.data) for m in reader.messages()]
    assert got == [(t, s, d) for t, _, s, d in rows]


def test_a_cut_file_compressed_closed_bag_is_an_error(
    tmp_path: Path, sample_messages: Callable[[int], list[Sample]]
) -> None:
    bag = tmp_path / "bag"
    compressed_bag(bag, StorageFormat.MCAP, CompressionMode.FILE, sample_messages(100))
    storage_file = bag / "bag.mcap.zstd"
    storage_file.write_bytes(storage_file.read_bytes()[:-100])
    with pytest.raises(BagError, match=r"bag .*bag: cannot read: Compressed file ended"):
        BagReader(bag)


def test_unreadable_sqlite3_storage_of_an_unclosed_bag_is_an_error(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "bag_0.db3").write_bytes(b"not a database" * 100)
    with pytest.raises(BagError, match=r"sqlite3 storage bag_0\.db3 is unreadable: file is not a"):
        BagReader(bag)
    (bag / "bag_0.db3").unlink()
    (bag / "bag_0.db3.zstd").write_bytes(b"not zstd either")
    with pytest.raises(BagError, match=r"bag .*bag: cannot copy bag_0\.db3\.zstd: "):
        BagReader(bag)
