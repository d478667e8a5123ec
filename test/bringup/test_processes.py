from __future__ import annotations

import signal
import sys
import textwrap
import threading
import time
from typing import TYPE_CHECKING

import pytest

from fracpd_ros.bringup import BringupError, Interrupted, Launch, StopFlag, child_environment

if TYPE_CHECKING:
    from pathlib import Path


def test_the_nodes_stay_on_this_machine_unless_widened(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ROS_LOCALHOST_ONLY", "0")
    monkeypatch.setenv("ROS_STATIC_PEERS", "10.0.0.7")
    env = child_environment(17, "LOCALHOST")
    assert (env["ROS_DOMAIN_ID"], env["ROS_AUTOMATIC_DISCOVERY_RANGE"]) == ("17", "LOCALHOST")
    assert env["ROS_STATIC_PEERS"] == ""
    assert "ROS_LOCALHOST_ONLY" not in env
    wide = child_environment(17, "SUBNET")
    assert (wide["ROS_AUTOMATIC_DISCOVERY_RANGE"], wide["ROS_STATIC_PEERS"]) == (
        "SUBNET",
        "10.0.0.7",
    )


SLEEPER = textwrap.dedent(
    """
    import signal, sys, time
    def stop(*_):
        with open(sys.argv[2], "a") as log:
            log.write(sys.argv[1] + "\\n")
        sys.exit(0)
    signal.signal(signal.SIGINT, stop)
    print("up", flush=True)
    time.sleep(60)
    """
)


def test_children_stop_in_reverse_order_whatever_ends_the_block(tmp_path: Path) -> None:
    order = tmp_path / "order.txt"
    launch = Launch({}, tmp_path)

    def start_and_fail() -> None:
        with launch:
            for name in ("recorder", "simulator", "controller"):
                argv = [sys.executable, "-c", SLEEPER, name, str(order)]
                launch.add(name, argv, pipe=True).wait_for_line(
                    "up", time.monotonic() + 30.0, StopFlag()
                )
            msg = "start-up failed"
            raise RuntimeError(msg)

    with pytest.raises(RuntimeError, match="start-up failed"):
        start_and_fail()
    assert order.read_text().split() == ["controller", "simulator", "recorder"]
    assert [child.status for child in launch.children] == [0, 0, 0]


def test_a_signal_is_raised_at_the_next_wait_not_inside_the_clean_up(tmp_path: Path) -> None:
    stop = StopFlag()
    previous = stop.install()
    launch = Launch({}, tmp_path)

    def wait_through_signals() -> None:
        with launch:
            argv = [sys.executable, "-c", SLEEPER, "a", "/dev/null"]
            child = launch.add("sleeper", argv, pipe=True)
            child.wait_for_line("up", time.monotonic() + 30.0, stop)
            signal.raise_signal(signal.SIGTERM)
            signal.raise_signal(signal.SIGINT)  # a second one changes nothing
            child.wait_for_line("never", time.monotonic() + 30.0, stop)

    try:
        with pytest.raises(Interrupted) as interrupted:
            wait_through_signals()
    finally:
        stop.restore(previous)
    assert interrupted.value.signum == signal.SIGTERM
    assert launch.children[0].status == 0


def test_a_child_that_dies_during_a_wait_is_named(tmp_path: Path) -> None:
    launch = Launch({}, tmp_path)
    with launch:
        waiting = launch.add(
            "recorder", [sys.executable, "-c", SLEEPER, "r", "/dev/null"], pipe=True
        )
        dying = launch.add("controller", [sys.executable, "-c", "import sys; sys.exit(3)"])
        dying.process.wait()
        with pytest.raises(BringupError, match="controller: exited with status 3 during the run"):
            waiting.wait_for_line("never", time.monotonic() + 30.0, StopFlag(), [dying])


SLOW_STOPPER = textwrap.dedent(
    """
    import signal, sys, time
    def stop(*_):
        time.sleep(0.5)
        with open(sys.argv[2], "a") as log:
            log.write(sys.argv[1] + "\\n")
        sys.exit(0)
    signal.signal(signal.SIGINT, stop)
    print("up", flush=True)
    time.sleep(60)
    """
)


def test_a_signal_while_the_children_stop_does_not_cut_the_stop_short(tmp_path: Path) -> None:
    order = tmp_path / "order.txt"
    stop = StopFlag()
    previous = stop.install()
    launch = Launch({}, tmp_path)
    try:
        with launch:
            for name in ("first", "second", "third"):
                argv = [sys.executable, "-c", SLOW_STOPPER, name, str(order)]
                launch.add(name, argv, pipe=True).wait_for_line("up", time.monotonic() + 30, stop)
            # Signals arrive while the block's exit stops the children, 0.5 s each.
            threading.Timer(0.2, signal.raise_signal, (signal.SIGINT,)).start()
            threading.Timer(0.7, signal.raise_signal, (signal.SIGTERM,)).start()
    finally:
        stop.restore(previous)
    assert order.read_text().split() == ["third", "second", "first"]
    assert [child.status for child in launch.children] == [0, 0, 0]
    assert stop.signum == signal.SIGINT
