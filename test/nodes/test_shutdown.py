"""Every node executable and fracpd-bringup stop cleanly on SIGINT and SIGTERM."""

from __future__ import annotations

import os
import select
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import IO, TYPE_CHECKING

import pytest

if TYPE_CHECKING:
    from collections.abc import Iterator

BIN = Path(sys.executable).parent
START_TIMEOUT_S = 60.0
STOP_TIMEOUT_S = 20.0


def executable(name: str) -> str:
    found = shutil.which(name, path=str(BIN))
    assert found is not None, f"{name} is not installed in {BIN} (make venv)"
    return found


def wait_for(stream: IO[bytes], text: str, timeout_s: float, seen: list[bytes]) -> bool:
    """Read raw output until a line contains ``text`` (buffered readline could hide it)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        ready, _, _ = select.select([stream], [], [], 0.2)
        if ready:
            chunk = os.read(stream.fileno(), 4096)
            if not chunk:
                return False
            seen.append(chunk)
            if any(text.encode() in line for line in b"".join(seen).splitlines()):
                return True
    return False


@pytest.fixture
def started(tmp_path: Path, domain_id: int) -> Iterator[list[subprocess.Popen[bytes]]]:
    """The four nodes, each up (it has logged that it is), in this test's domain."""
    assert os.environ["ROS_DOMAIN_ID"] == str(domain_id)
    nodes = [  # each with what it logs once it is up
        ([executable("rotor_sim_node")], "ready"),
        ([executable("controller_node")], "ready"),
        ([executable("trajectory_node")], "ready"),
        ([executable("recorder_node"), "--ros-args", "-p", f"bag:={tmp_path / 'b'}"], "recording"),
    ]
    processes = [
        subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, bufsize=0)
        for argv, _ in nodes
    ]
    try:
        for process, (_, text) in zip(processes, nodes, strict=True):
            seen: list[bytes] = []
            assert process.stderr is not None
            assert wait_for(process.stderr, text, START_TIMEOUT_S, seen), b"".join(seen)
        yield processes
    finally:
        for process in processes:
            if process.poll() is None:
                process.kill()
                process.wait()


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_every_node_exits_0_without_a_traceback(
    started: list[subprocess.Popen[bytes]], signum: signal.Signals
) -> None:
    time.sleep(0.5)  # let them work a little (timers, discovery, messages)
    for process in started:
        process.send_signal(signum)
    for process in started:
        _, stderr = process.communicate(timeout=STOP_TIMEOUT_S)
        assert process.returncode == 0, stderr
        assert b"Traceback" not in stderr, stderr


def _children_of_domain(domain_id: int) -> list[int]:
    """Node processes still running in ``domain_id`` (from /proc)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            environ = (entry / "environ").read_bytes().split(b"\0")
            cmdline = (entry / "cmdline").read_bytes()
        except OSError:
            continue
        if f"ROS_DOMAIN_ID={domain_id}".encode() in environ and b"_node" in cmdline:
            found.append(int(entry.name))
    return found


@pytest.mark.parametrize(
    ("signum", "status", "children", "repeat"),
    [
        (signal.SIGINT, 130, 3, False),
        (signal.SIGTERM, 143, 3, False),
        (signal.SIGINT, 130, 1, False),
        (signal.SIGINT, 130, 3, True),
    ],
    ids=["SIGINT", "SIGTERM", "SIGINT at start-up", "SIGINT twice"],
)
def test_bringup_stops_its_nodes_and_exits_without_a_traceback(
    domain_id: int, signum: signal.Signals, status: int, children: int, *, repeat: bool
) -> None:
    # A signal while the nodes start, or a second one while they are stopped, leaves none.
    bringup = subprocess.Popen(
        [
            executable("fracpd-bringup"),
            "--law",
            "pd",
            "--mode",
            "realtime",
            "--domain-id",
            str(domain_id),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        bufsize=0,
    )
    try:
        seen: list[bytes] = []
        assert bringup.stdout is not None
        assert wait_for(bringup.stdout, "PD ...", START_TIMEOUT_S, seen), b"".join(seen)
        deadline = time.monotonic() + START_TIMEOUT_S
        while len(_children_of_domain(domain_id)) < children and time.monotonic() < deadline:
            assert bringup.poll() is None, bringup.communicate()
            time.sleep(0.01)
        assert len(_children_of_domain(domain_id)) >= children  # recorder, sim, controller
        bringup.send_signal(signum)
        if repeat:
            time.sleep(0.05)
            bringup.send_signal(signum)
        _, stderr = bringup.communicate(timeout=STOP_TIMEOUT_S * 2)
    finally:
        if bringup.poll() is None:
            bringup.kill()
            bringup.wait()
    assert bringup.returncode == status, stderr
    assert f"interrupted by {signum.name}".encode() in stderr
    assert b"Traceback" not in stderr, stderr
    assert _children_of_domain(domain_id) == []
