from __future__ import annotations

import errno
import json
import os
import shutil
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from rosbags.interfaces import QosTime as T
from rosbags.rosbag2 import Reader
from ruamel.yaml import YAML

from fracpd_ros.bag import BagError, BagReader, BagWriter, StorageFormat, jazzy_typestore

if TYPE_CHECKING:
    from collections.abc import Callable, Iterator

    Sample = tuple[str, str, int, bytes]

INFINITE = T(9223372036, 854775807)
RELIABLE_KEEP_LAST_1 = Qos(
    QosHistory.KEEP_LAST,
    1,
    QosReliability.RELIABLE,
    QosDurability.VOLATILE,
    INFINITE,
    INFINITE,
    QosLiveliness.AUTOMATIC,
    INFINITE,
    avoid_ros_namespace_conventions=False,
)


def write_bag(path: Path, rows: list[Sample], storage: StorageFormat = StorageFormat.MCAP) -> None:
    with BagWriter(path, storage=storage) as writer:
        for topic, msgtype in dict.fromkeys((r[0], r[1]) for r in rows):
            writer.add_topic(topic, msgtype, offered_qos=[RELIABLE_KEEP_LAST_1])
        for topic, _, stamp, data in rows:
            writer.write(topic, stamp, data)
        writer.set_custom_data("fracpd.law", "pdd_half")


def metadata(path: Path) -> dict[str, object]:
    loaded: dict[str, dict[str, object]] = YAML(typ="safe").load(path / "metadata.yaml")
    return loaded["rosbag2_bagfile_information"]


@pytest.mark.parametrize("storage", list(StorageFormat))
def test_round_trip_keeps_bytes_order_and_custom_data(
    tmp_path: Path, storage: StorageFormat, sample_messages: Callable[[int], list[Sample]]
) -> None:
    rows = sample_messages(300)
    write_bag(tmp_path / "bag", rows, storage)
    with BagReader(tmp_path / "bag") as reader:
        got = [(m.topic, m.log_time_ns, m.data) for m in reader.messages()]
        info = reader.info
    assert got == [(t, s, d) for t, _, s, d in rows]
    assert info.closed
    assert info.storage is storage
    assert info.message_count == 600
    assert (info.start_ns, info.end_ns) == (0, 299_000_500)
    assert info.custom_data == {"fracpd.law": "pdd_half"}
    assert info.ros_distro == "jazzy"
    assert info.topics["/joint_states"].offered_qos == (RELIABLE_KEEP_LAST_1,)
    assert info.topics["/command"].message_count == 300


def test_metadata_has_the_fields_rosbag2_jazzy_reads(
    tmp_path: Path, sample_messages: Callable[[int], list[Sample]]
) -> None:
    write_bag(tmp_path / "bag", sample_messages(5))
    meta = metadata(tmp_path / "bag")
    assert meta["version"] == 9
    assert meta["storage_identifier"] == "mcap"
    assert meta["ros_distro"] == "jazzy"
    assert meta["relative_file_paths"] == ["bag.mcap"]
    assert meta["message_count"] == 10
    assert meta["custom_data"] == {"fracpd.law": "pdd_half"}
    topics = {
        t["topic_metadata"]["name"]: t
        for t in meta["topics_with_message_count"]  # type: ignore[attr-defined]
    }
    joint = topics["/joint_states"]["topic_metadata"]
    assert joint["type"] == "sensor_msgs/msg/JointState"
    assert joint["serialization_format"] == "cdr"
    # v9: a list of profiles with lower-case policy names, as rosbag2 Jazzy writes.
    assert joint["offered_qos_profiles"] == [
        {
            "history": "keep_last",
            "depth": 1,
            "reliability": "reliable",
            "durability": "volatile",
            "deadline": {"sec": 9223372036, "nsec": 854775807},
            "lifespan": {"sec": 9223372036, "nsec": 854775807},
            "liveliness": "automatic",
            "liveliness_lease_duration": {"sec": 9223372036, "nsec": 854775807},
            "avoid_ros_namespace_conventions": False,
        }
    ]
    # The hash the installed Jazzy message package ships (rosidl type description).
    share = Path(sys.prefix, "share", "sensor_msgs")
    description = json.loads((share / "msg" / "JointState.json").read_text())
    shipped = {h["type_name"]: h["hash_string"] for h in description["type_hashes"]}
    assert joint["type_description_hash"] == shipped["sensor_msgs/msg/JointState"]
    assert topics["/command"]["message_count"] == 5


def test_mcap_records_match_rosbag2_storage_mcap(
    tmp_path: Path, sample_messages: Callable[[int], list[Sample]]
) -> None:
    write_bag(tmp_path / "bag", sample_messages(3))
    store = jazzy_typestore()
    with (tmp_path / "bag" / "bag.mcap").open("rb") as stream:
        reader = make_reader(stream)
        header, summary = reader.get_header(), reader.get_summary()
        records = list(reader.iter_metadata())
    assert summary is not None
    assert header.profile == "ros2"
    schemas = {s.name: s for s in summary.schemas.values()}
    joint = schemas["sensor_msgs/msg/JointState"]
    assert joint.encoding == "ros2msg"
    assert (
        joint.data.decode() == store.generate_msgdef("sensor_msgs/msg/JointState", ros_version=2)[0]
    )
    assert "MSG: std_msgs/Header" in joint.data.decode()
    channel = next(c for c in summary.channels.values() if c.topic == "/joint_states")
    assert channel.message_encoding == "cdr"
    assert channel.metadata["topic_type_hash"] == store.hash_rihs01("sensor_msgs/msg/JointState")
    assert YAML(typ="safe").load(channel.metadata["offered_qos_profiles"])[0]["history"] == (
        "keep_last"
    )
    (rosbag2,) = (r for r in records if r.name == "rosbag2")
    assert "ros_distro: jazzy" in rosbag2.metadata["serialized_metadata"]


def test_rosbags_and_mcap_readers_see_the_same_messages(
    tmp_path: Path, sample_messages: Callable[[int], list[Sample]]
) -> None:
    rows = sample_messages(200)
    write_bag(tmp_path / "bag", rows)
    store = jazzy_typestore()
    with Reader(tmp_path / "bag") as reader:
        ours = [
            (c.topic, t, cast("Any", store.deserialize_cdr(d, c.msgtype)))
            for c, t, d in reader.messages()
        ]
    with (tmp_path / "bag" / "bag.mcap").open("rb") as stream:
        theirs = [
            (channel.topic, message.log_time, decoded, message.data)
            for _, channel, message, decoded in make_reader(
                stream, decoder_factories=[DecoderFactory()]
            ).iter_decoded_messages()
        ]
    assert len(ours) == len(theirs) == 400
    assert [r[3] for r in theirs] == [r[3] for r in rows]
    for (topic, stamp, mine), (topic2, stamp2, other, _) in zip(ours, theirs, strict=True):
        assert (topic, stamp) == (topic2, stamp2)
        if topic == "/joint_states":
            assert (mine.header.stamp.sec, mine.header.stamp.nanosec) == (
                other.header.stamp.sec,
                other.header.stamp.nanosec,
            )
            assert list(mine.name) == list(other.name)
            np.testing.assert_array_equal(mine.position, other.position)
            np.testing.assert_array_equal(mine.effort, other.effort)
        else:
            np.testing.assert_array_equal(mine.data, other.data)


def test_sqlite3_schema_and_messages(
    tmp_path: Path, sample_messages: Callable[[int], list[Sample]]
) -> None:
    write_bag(tmp_path / "bag", sample_messages(4), StorageFormat.SQLITE3)
    meta = metadata(tmp_path / "bag")
    assert (meta["storage_identifier"], meta["ros_distro"]) == ("sqlite3", "jazzy")
    with Reader(tmp_path / "bag" / "bag.db3") as reader:
        assert reader.message_count == 8
        assert {c.digest for c in reader.connections} == {
            jazzy_typestore().hash_rihs01("sensor_msgs/msg/JointState"),
            jazzy_typestore().hash_rihs01("std_msgs/msg/Float64MultiArray"),
        }


def test_periodic_flush_puts_messages_in_the_file(
    tmp_path: Path, sample_messages: Callable[[int], list[Sample]]
) -> None:
    now = [0.0]
    writer = BagWriter(tmp_path / "bag", flush_interval_s=0.5, clock=lambda: now[0])
    writer.add_topic("/joint_states", "sensor_msgs/msg/JointState")
    rows = [r for r in sample_messages(10) if r[0] == "/joint_states"]
    for k, (topic, _, stamp, data) in enumerate(rows):
        now[0] = 0.1 * k
        writer.write(topic, stamp, data)
    # Flushed at t = 0.5 s (6 messages); t = 0.9 s is not due yet.
    assert writer.flushed_count == 6
    size = writer.storage_file.stat().st_size
    now[0] = 1.0
    writer.flush_if_due()
    assert writer.flushed_count == 10
    assert writer.storage_file.stat().st_size > size
    writer.close()


def test_existing_output_directory_is_refused(tmp_path: Path) -> None:
    (tmp_path / "bag").mkdir()
    with pytest.raises(BagError, match=r"exists; a bag is never overwritten"):
        BagWriter(tmp_path / "bag")
    assert list((tmp_path / "bag").iterdir()) == []


@contextmanager
def tmpfs(where: Path, options: str) -> Iterator[Path]:
    """A tmpfs mounted at ``where`` (needs root), unmounted afterwards."""
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("mounting a tmpfs needs root")
    where.mkdir()
    mounted = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(where)],  # noqa: S607
        check=False,
        capture_output=True,
    )
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs: {mounted.stderr.decode().strip()}")
    try:
        yield where
    finally:
        subprocess.run(["umount", str(where)], check=True)  # noqa: S607


@contextmanager
def unwritable_directory(tmp_path: Path) -> Iterator[Path]:
    """A directory this process cannot create entries in (root: read-only tmpfs)."""
    if os.geteuid() == 0:
        with tmpfs(tmp_path / "ro", "ro,size=64k") as directory:
            yield directory
        return
    directory = tmp_path / "ro"
    directory.mkdir(mode=0o555)
    try:
        yield directory
    finally:
        directory.chmod(0o755)


def test_unwritable_output_directory_is_a_clear_error(tmp_path: Path) -> None:
    with (
        unwritable_directory(tmp_path) as parent,
        pytest.raises(BagError, match=r"cannot create the bag: (Read-only|Permission)"),
    ):
        BagWriter(parent / "bag")


def test_full_disk_is_raised_and_flushed_data_stay_readable(
    tmp_path: Path, sample_messages: Callable[[int], list[Sample]]
) -> None:
    rows = [r for r in sample_messages(2000) if r[0] == "/joint_states"]
    with tmpfs(tmp_path / "small", "size=64k") as disk:
        writer = BagWriter(disk / "bag")
        writer.add_topic("/joint_states", "sensor_msgs/msg/JointState")
        writer.write(*rows[0][::2], rows[0][3])
        writer.flush()

        def fill() -> None:
            for topic, _, stamp, data in rows[1:]:
                writer.write(topic, stamp, data)
                writer.flush()

        with pytest.raises(BagError, match=r"No space left on device") as raised:
            fill()
        flushed = writer.flushed_count
        assert 1 <= flushed < len(rows)
        assert f"{flushed} of {flushed + 1} accepted messages were flushed" in str(raised.value)
        with pytest.raises(BagError, match=r"not writable after an earlier failure"):
            writer.write(*rows[0][::2], rows[0][3])
        with pytest.raises(BagError, match=r"No space left"):
            writer.close()
        with BagReader(disk / "bag") as reader:
            assert not reader.info.closed
            assert [m.data for m in reader.messages()] == [r[3] for r in rows[:flushed]]


class _FullDisk:
    """File wrapper that fails every write with ENOSPC once armed."""

    def __init__(self, wrapped: object) -> None:
        self._wrapped = wrapped
        self.armed = False

    def write(self, data: bytes) -> int:
        if self.armed:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return self._wrapped.write(data)  # type: ignore[attr-defined, no-any-return]

    def __getattr__(self, name: str) -> object:
        return getattr(self._wrapped, name)


def test_injected_enospc_is_raised_not_lost(
    tmp_path: Path, sample_messages: Callable[[int], list[Sample]]
) -> None:
    writer = BagWriter(tmp_path / "bag")
    writer.add_topic("/command", "std_msgs/msg/Float64MultiArray")
    rows = [r for r in sample_messages(4) if r[0] == "/command"]
    writer.write(*rows[0][::2], rows[0][3])
    writer.flush()
    storage = writer._writer.storage  # noqa: SLF001 - fault injection below the writer
    full = _FullDisk(storage.bio)  # type: ignore[union-attr]
    storage.bio = full  # type: ignore[union-attr]
    full.armed = True
    writer.write(*rows[1][::2], rows[1][3])  # buffered in the pending chunk
    with pytest.raises(BagError, match=r"flushing failed: No space left on device\. 1 of 2"):
        writer.flush()
    with pytest.raises(BagError, match=r"earlier failure"):
        writer.flush()
    writer.abort()
    with BagReader(tmp_path / "bag") as reader:
        assert [m.data for m in reader.messages()] == [rows[0][3]]


def test_bad_topics_and_intervals_are_refused(tmp_path: Path) -> None:
    with pytest.raises(BagError, match=r"flush_interval_s = 0.0: must be a finite time > 0"):
        BagWriter(tmp_path / "a", flush_interval_s=0.0)
    assert not (tmp_path / "a").exists()
    with BagWriter(tmp_path / "b") as writer:
        with pytest.raises(BagError, match=r"'my_msgs/msg/Thing' is not a ROS 2 Jazzy standard"):
            writer.add_topic("/x", "my_msgs/msg/Thing")
        with pytest.raises(BagError, match=r"has hash RIHS01_00 on the graph"):
            writer.add_topic("/x", "std_msgs/msg/Float64MultiArray", type_hash="RIHS01_00")
        writer.add_topic("/x", "std_msgs/msg/Float64MultiArray")
        with pytest.raises(BagError, match=r"topic /x: already in bag"):
            writer.add_topic("/x", "std_msgs/msg/Float64MultiArray")
        with pytest.raises(BagError, match=r"topic /y: not added"):
            writer.write("/y", 0, b"")
