from __future__ import annotations

import subprocess
import sys
from typing import TYPE_CHECKING

import pytest
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader
from rosbags.rosbag2 import Reader, ReaderError

from fracpd_ros.bag import BagError, BagReader, StorageFormat, recover_bag

if TYPE_CHECKING:
    from collections.abc import Callable
    from pathlib import Path

KILLED_WRITER = """
import os, signal, sys
from fracpd_ros.bag import BagWriter
storage, path, flushed, pending = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
writer = BagWriter(path, storage=storage)
writer.add_topic("/x", "std_msgs/msg/Float64MultiArray")
data = bytes.fromhex(sys.stdin.read())
for k in range(flushed):
    writer.write("/x", k, data)
writer.flush()
for k in range(flushed, flushed + pending):
    writer.write("/x", k, data)
os.kill(os.getpid(), signal.SIGKILL)
"""
FLUSHED, PENDING = 700, 300


@pytest.fixture
def payload(float_array_cdr: Callable[[list[float], list[str] | None], bytes]) -> bytes:
    return float_array_cdr([1.0, 2.0], ["a", "b"])


def killed_bag(path: Path, storage: StorageFormat, payload: bytes) -> Path:
    """A bag whose writer flushed 700 messages, accepted 300 more, and was SIGKILLed."""
    done = subprocess.run(
        [sys.executable, "-c", KILLED_WRITER, storage.value, str(path), str(FLUSHED), str(PENDING)],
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
