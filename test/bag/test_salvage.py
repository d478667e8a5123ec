"""Salvage of MCAP storage files that were never closed, written here with ``mcap``'s writer."""

from __future__ import annotations

import struct
import sys
import tracemalloc
from typing import TYPE_CHECKING

import numpy as np
import pytest
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader, make_reader
from mcap.writer import CompressionType, Writer

from fracpd_ros.bag import BagError, BagReader, jazzy_typestore, recover_bag

if sys.version_info >= (3, 14):
    from compression import zstd
else:
    from backports import zstd

if TYPE_CHECKING:
    from collections.abc import Sequence
    from pathlib import Path

    Row = tuple[str, int, bytes]

ARRAY = "std_msgs/msg/Float64MultiArray"
JOINT_STATE = "sensor_msgs/msg/JointState"
# As rosbag2 Jazzy's MCAP plugin stores a channel's QoS (v9 keys, lower-case policies).
QOS_YAML = """- history: keep_last
  depth: 10
  reliability: reliable
  durability: volatile
  deadline: {sec: 9223372036, nsec: 854775807}
  lifespan: {sec: 9223372036, nsec: 854775807}
  liveliness: automatic
  liveliness_lease_duration: {sec: 9223372036, nsec: 854775807}
  avoid_ros_namespace_conventions: false"""


def write_mcap(  # noqa: PLR0913 - what the storage file holds and how it is laid out
    path: Path,
    rows: Sequence[Row],
    *,
    compression: CompressionType = CompressionType.NONE,
    chunk_size: int = 1024,
    msgtypes: dict[str, str] | None = None,
    qos: str = QOS_YAML,
) -> bytes:
    """An MCAP storage file as rosbag2 writes one (ros2 profile, cdr channels), closed.

    Channels are registered in the order their topics first appear in ``rows``, so
    channel ids depend on that order. Returns the file's bytes.
    """
    store = jazzy_typestore()
    with path.open("wb") as stream:
        writer = Writer(stream, chunk_size=chunk_size, compression=compression)
        writer.start(profile="ros2", library="test")
        channels: dict[str, int] = {}
        for topic, _, _ in rows:
            if topic not in channels:
                msgtype = (msgtypes or {}).get(topic, ARRAY)
                definition = store.generate_msgdef(msgtype, ros_version=2)[0]
                schema = writer.register_schema(msgtype, "ros2msg", definition.encode())
                metadata = {
                    "offered_qos_profiles": qos,
                    "topic_type_hash": store.hash_rihs01(msgtype),
                }
                channels[topic] = writer.register_channel(topic, "cdr", schema, metadata)
        for topic, stamp, data in rows:
            writer.add_message(channels[topic], stamp, data, stamp)
        writer.finish()
    return path.read_bytes()


def rows_of(count: int, size: int = 40, start: int = 0) -> list[Row]:
    """``count`` messages alternating on /a and /b, 1 ms apart, each a distinct payload."""
    return [
        ("/a" if k % 2 == 0 else "/b", 1_000_000 * k, k.to_bytes(4, "little") * (size // 4))
        for k in range(start, start + count)
    ]


def read(bag: Path) -> list[Row]:
    with BagReader(bag) as reader:
        return [(m.topic, m.log_time_ns, m.data) for m in reader.messages()]


def mcap_stream_count(path: Path) -> int:
    """Messages ``mcap``'s non-seeking reader yields before the cut (an independent reader)."""
    seen = 0
    with path.open("rb") as stream:
        try:
            for _ in NonSeekingReader(stream).iter_messages(log_time_order=False):
                seen += 1
        except (EndOfFile, struct.error):  # cut at a record, or within a fixed-size field
            pass
    return seen


@pytest.mark.parametrize(
    ("compression", "name"),
    [(CompressionType.NONE, ""), (CompressionType.LZ4, "lz4"), (CompressionType.ZSTD, "zstd")],
    ids=["uncompressed", "lz4", "zstd"],
)
def test_chunks_compressed_or_not_are_read_up_to_the_cut(
    tmp_path: Path, compression: CompressionType, name: str
) -> None:
    bag, rows = tmp_path / "bag", rows_of(120)
    bag.mkdir()
    storage = bag / "bag.mcap"
    content = write_mcap(storage, rows, compression=compression)
    with storage.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    chunks = summary.chunk_indexes
    assert len(chunks) > 5
    assert {c.compression for c in chunks} == {name}
    for chunk in chunks:
        end = chunk.chunk_start_offset + chunk.chunk_length
        # log time k ms is message k: a chunk ends with message message_end_time / 1 ms.
        through_chunk = chunk.message_end_time // 1_000_000 + 1
        before_chunk = chunk.message_start_time // 1_000_000
        for cut, expected in (
            (end, through_chunk),  # cut just after the chunk
            (end - 1, before_chunk),  # its last byte missing
            (chunk.chunk_start_offset + chunk.chunk_length // 2, before_chunk),
            (chunk.chunk_start_offset + 4, before_chunk),  # within its length field
        ):
            storage.write_bytes(content[:cut])
            assert read(bag) == rows[:expected], f"cut at byte {cut}"
            assert mcap_stream_count(storage) == expected


def test_salvage_streams_the_file_instead_of_reading_it_whole(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    bag.mkdir()
    storage = bag / "bag.mcap"
    random = np.random.default_rng(0)
    size = 64 * 1024
    rows = [("/a", k, random.bytes(size)) for k in range(640)]  # 40 MiB, incompressible
    content = write_mcap(storage, rows, compression=CompressionType.ZSTD, chunk_size=2**20)
    del rows
    storage.write_bytes(content[: len(content) - 3 * 2**20 // 2])  # killed in a chunk
    file_size = storage.stat().st_size
    tracemalloc.start()
    try:
        with BagReader(bag) as reader:
            received = sum(len(m.data) for m in reader.messages())
            count = reader.info.message_count
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert count == mcap_stream_count(storage) > 600
    assert received == count * size
    assert file_size > 38 * 2**20
    assert peak < file_size / 8, (
        f"peak {peak / 2**20:.1f} MiB reading a {file_size / 2**20:.1f} MiB file"
    )


def test_split_files_are_read_in_index_order_each_with_its_own_channels(tmp_path: Path) -> None:
    bag = tmp_path / "run"
    bag.mkdir()
    expected: list[Row] = []
    for index in range(12):
        # Even files define /a first (channel 1), odd ones /b: ids are per file.
        first, second = ("/a", "/b") if index % 2 == 0 else ("/b", "/a")
        rows = [(first, 10 * index, b"first"), (second, 10 * index + 1, bytes([index]))]
        content = write_mcap(bag / f"run_{index}.mcap", rows)
        expected += rows
    # The last file, still being written, was cut after its data (no summary yet).
    (bag / "run_11.mcap").write_bytes(content[:-40])
    assert read(bag) == expected  # name order would put run_10 and run_11 after run_1
    with BagReader(bag) as reader:
        assert not reader.info.closed
        assert reader.info.topics["/a"].message_count == 12
        assert (reader.info.start_ns, reader.info.end_ns) == (0, 111)


def test_channels_keep_rosbag2_qos_and_type_hash(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    bag.mkdir()
    write_mcap(bag / "bag.mcap", rows_of(4), msgtypes={"/b": JOINT_STATE})
    (bag / "bag.mcap").write_bytes((bag / "bag.mcap").read_bytes()[:-40])
    with BagReader(bag) as reader:
        topics = reader.info.topics
    assert topics["/b"].msgtype == JOINT_STATE
    assert topics["/b"].type_hash == jazzy_typestore().hash_rihs01(JOINT_STATE)
    (qos,) = topics["/a"].offered_qos
    assert (qos.history.name, qos.depth, qos.reliability.name) == ("KEEP_LAST", 10, "RELIABLE")


def test_file_compressed_split_files_are_decompressed_and_a_half_compressed_one_skipped(
    tmp_path: Path,
) -> None:
    bag = tmp_path / "bag"
    bag.mkdir()
    first, second, third = rows_of(30), rows_of(30, start=30), rows_of(30, start=60)
    content = write_mcap(bag / "bag_0.mcap", first)
    with zstd.open(bag / "bag_0.mcap.zstd", "wb") as compressed:
        compressed.write(content)
    (bag / "bag_0.mcap").unlink()
    # Killed while compressing file 1: the uncompressed file is whole, the .zstd is not.
    content = write_mcap(bag / "bag_1.mcap", second)
    with zstd.open(bag / "bag_1.mcap.zstd", "wb") as compressed:
        compressed.write(content[: len(content) // 2])
    cut = write_mcap(bag / "bag_2.mcap", third)
    (bag / "bag_2.mcap").write_bytes(cut[:-40])
    assert read(bag) == first + second + third
    recovered = recover_bag(bag)
    with BagReader(recovered) as reader:
        assert reader.info.closed
        assert [(m.topic, m.log_time_ns, m.data) for m in reader.messages()] == (
            first + second + third
        )


def test_a_cut_compressed_file_is_read_up_to_its_cut(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    bag.mkdir()
    rows = rows_of(3000, size=400)  # 1.3 MB: zstd blocks of 128 KiB, each decodable alone
    content = write_mcap(tmp_path / "whole.mcap", rows)
    with zstd.open(bag / "bag_0.mcap.zstd", "wb") as compressed:
        compressed.write(content)
    whole = (bag / "bag_0.mcap.zstd").read_bytes()
    (bag / "bag_0.mcap.zstd").write_bytes(whole[: len(whole) // 2])
    with BagReader(bag) as reader:
        count = reader.info.message_count
        assert [(m.topic, m.log_time_ns, m.data) for m in reader.messages()] == rows[:count]
    assert 0 < count < 3000


def test_an_empty_last_split_file_is_skipped(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    bag.mkdir()
    write_mcap(bag / "bag_0.mcap", rows_of(6))
    (bag / "bag_1.mcap").write_bytes(b"")  # killed just after opening it
    assert read(bag) == rows_of(6)


@pytest.mark.parametrize("kept", [0, 5, 12], ids=["empty", "in_magic", "in_header"])
def test_a_file_cut_in_its_header_is_an_error_naming_it(tmp_path: Path, kept: int) -> None:
    bag = tmp_path / "bag"
    bag.mkdir()
    content = write_mcap(bag / "bag.mcap", rows_of(6))
    (bag / "bag.mcap").write_bytes(content[:kept])
    with pytest.raises(BagError, match=rf"nothing readable: .*bag\.mcap \({kept} bytes\)"):
        BagReader(bag)


def test_a_file_that_is_not_mcap_is_an_error(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "bag.mcap").write_bytes(b"SQLite format 3\x00 and more")
    with pytest.raises(BagError, match=r"bag .*bag: bag\.mcap is not an MCAP file \(bad magic\)"):
        BagReader(bag)


def test_an_unsupported_chunk_compression_is_an_error_not_misread(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    bag.mkdir()
    content = write_mcap(bag / "bag.mcap", rows_of(6), compression=CompressionType.ZSTD)
    zstd_name = len("zstd").to_bytes(4, "little") + b"zstd"
    other = content.replace(zstd_name, len("brot").to_bytes(4, "little") + b"brot", 1)
    (bag / "bag.mcap").write_bytes(other[:-40])
    with pytest.raises(BagError, match=r"bag\.mcap holds a chunk compressed with 'brot'"):
        BagReader(bag)


def test_a_damaged_chunk_is_an_error_not_misread(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    bag.mkdir()
    rows = [("/a", 0, b"intact payload")]
    content = write_mcap(bag / "bag.mcap", rows)  # chunks carry a CRC
    (bag / "bag.mcap").write_bytes(content.replace(b"intact", b"broken")[:-40])
    with pytest.raises(BagError, match=r"bag\.mcap holds a damaged chunk: crc validation failed"):
        BagReader(bag)


def test_a_damaged_compressed_file_is_an_error(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    bag.mkdir()
    with zstd.open(bag / "bag_0.mcap.zstd", "wb") as compressed:
        compressed.write(write_mcap(tmp_path / "whole.mcap", rows_of(6)))
    content = bytearray((bag / "bag_0.mcap.zstd").read_bytes())
    content[0] ^= 0xFF  # in the zstd frame's magic number
    (bag / "bag_0.mcap.zstd").write_bytes(bytes(content))
    with pytest.raises(BagError, match=r"bag_0\.mcap\.zstd is damaged"):
        BagReader(bag)


def write_records(path: Path, *, schema_id: int, channel_id: int) -> None:
    """A file whose channel names schema ``schema_id`` and whose message channel ``channel_id``."""
    with path.open("wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2", library="test")
        writer.register_schema(ARRAY, "ros2msg", b"float64[] data")
        writer.register_channel("/a", "cdr", schema_id, {})
        writer.add_message(channel_id, 0, b"data", 0)
        writer.finish()


@pytest.mark.parametrize(
    ("schema_id", "channel_id", "message"),
    [
        (1, 2, r"holds a message on channel 2, which it does not define before"),
        (2, 1, r"bag\.mcap: channel 1 \(/a\) has schema 2, which the file does not define"),
    ],
    ids=["undefined_channel", "undefined_schema"],
)
def test_records_referring_to_undefined_ones_are_an_error(
    tmp_path: Path, schema_id: int, channel_id: int, message: str
) -> None:
    bag = tmp_path / "bag"
    bag.mkdir()
    write_records(bag / "bag.mcap", schema_id=schema_id, channel_id=channel_id)
    with pytest.raises(BagError, match=message):
        BagReader(bag)


def test_unreadable_qos_of_a_channel_is_an_error_naming_it(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    bag.mkdir()
    write_mcap(bag / "bag.mcap", rows_of(2), qos="[unclosed")
    with pytest.raises(BagError, match=r"bag\.mcap: channel 1 \(/a\): Could not load YAML"):
        BagReader(bag)


def test_a_topic_whose_type_changes_between_files_is_an_error(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    bag.mkdir()
    write_mcap(bag / "bag_0.mcap", [("/x", 0, b"a")])
    write_mcap(bag / "bag_1.mcap", [("/x", 1, b"b")], msgtypes={"/x": JOINT_STATE})
    with pytest.raises(
        BagError, match=rf"topic /x is {ARRAY}, but {JOINT_STATE} in bag_1\.mcap; a topic has one"
    ):
        BagReader(bag)


@pytest.mark.parametrize(
    ("names", "message"),
    [
        (
            ["bag_0.mcap", "bag_1.db3"],
            r"storage files of mixed formats \(bag_0\.mcap, bag_1\.db3\)",
        ),
        (["a.mcap", "b.mcap"], r"cannot order its storage files a\.mcap, b\.mcap: a\.mcap has no"),
        (["a_0.mcap", "b_0.mcap"], r"split index 0 names a_0\.mcap, b_0\.mcap; cannot tell"),
    ],
    ids=["mixed_formats", "no_split_index", "same_split_index"],
)
def test_storage_files_that_cannot_be_one_bag_are_an_error(
    tmp_path: Path, names: list[str], message: str
) -> None:
    bag = tmp_path / "bag"
    bag.mkdir()
    for name in names:
        (bag / name).write_bytes(b"")
    with pytest.raises(BagError, match=message):
        BagReader(bag)
