"""The node processes of a run: started from the installed executables, stopped in order.

:class:`Launch` starts :class:`Child` processes one by one and stops them in the
reverse order on leaving its ``with`` block, whatever ended it; a
:class:`StopFlag` turns SIGINT and SIGTERM into a flag that the waits poll, so no
exception lands in the middle of stopping the children. No ROS import.
"""

from __future__ import annotations

import os
import select
import shutil
import signal
import subprocess
import sys
import time
from contextlib import ExitStack
from pathlib import Path
from typing import TYPE_CHECKING, Final, Self

from fracpd_ros.bringup.errors import BringupError
from fracpd_ros.loop.parameters import override_argument, write_params_file

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence
    from types import FrameType, TracebackType

    SignalHandler = Callable[[int, FrameType | None], object] | int | signal.Handlers | None

    from fracpd_ros.aliases import ParameterValue

STOP_TIMEOUT_S: Final = 15.0
"""Longest wait for a child to stop after SIGINT before it is killed, s."""
POLL_S: Final = 0.1
"""Longest wait before a signal or a dead node is noticed, s."""


class Interrupted(Exception):  # noqa: N818 - a signal, not an error
    """SIGINT or SIGTERM arrived; carries the signal number."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


STOP_SIGNALS: Final = (signal.SIGINT, signal.SIGTERM)


class StopFlag:
    """SIGINT and SIGTERM as a flag that the waits poll (:meth:`check`).

    The handler only records the signal, so no exception lands in the middle
    of stopping the nodes: clean-up runs to its end whatever arrives meanwhile.
    """

    def __init__(self) -> None:
        self.signum: int | None = None

    def install(self) -> dict[int, SignalHandler]:
        """Handle SIGINT and SIGTERM from now on; the handlers they had (for :meth:`restore`)."""
        return {signum: signal.signal(signum, self._on_signal) for signum in STOP_SIGNALS}

    @staticmethod
    def restore(handlers: dict[int, SignalHandler]) -> None:
        """Put back the handlers :meth:`install` replaced."""
        for signum, handler in handlers.items():
            signal.signal(signum, handler)

    def _on_signal(self, signum: int, _frame: FrameType | None) -> None:
        if self.signum is None:  # the first one counts: a terminal's Ctrl-C comes twice
            self.signum = signum

    def check(self) -> None:
        """Raise :class:`Interrupted` if a signal has arrived."""
        if self.signum is not None:
            raise Interrupted(self.signum)


def executable(name: str) -> str:
    """Path of an installed node executable.

    Looked up next to this program (``lib/fracpd_ros`` of a colcon install, or
    the venv's ``bin``), then next to the Python interpreter, then on PATH.
    """
    here = Path(sys.argv[0]).resolve().parent
    search = os.pathsep.join((str(here), str(Path(sys.executable).parent)))
    found = shutil.which(name, path=search) or shutil.which(name)
    if found is None:
        msg = f"{name}: not installed in {search} nor on PATH (run `make venv`)"
        raise BringupError(msg)
    return found


def child_environment(domain_id: int, discovery_range: str) -> dict[str, str]:
    """The current environment with the DDS scope of the run."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = discovery_range
    env.pop("ROS_LOCALHOST_ONLY", None)  # deprecated; would override the range
    if discovery_range == "LOCALHOST":
        env["ROS_STATIC_PEERS"] = ""
    return env


def _ros_args(values: dict[str, ParameterValue]) -> list[str]:
    """``--ros-args -p name:=value ...``."""
    argv = ["--ros-args"]
    for name, value in values.items():
        argv += ["-p", override_argument(name, value)]
    return argv


class Child:
    """A node process, its log file and, if piped, the lines of its stdout.

    A context manager: leaving the ``with`` block stops the process
    (:meth:`stop`), whatever happened inside it.
    """

    def __init__(  # noqa: PLR0913 - a process and how to watch it
        self,
        name: str,
        argv: Sequence[str],
        env: dict[str, str],
        log_dir: Path,
        *,
        pipe: bool,
        may_finish: bool = False,
    ) -> None:
        self.name = name
        self.log = log_dir / f"{name}.log"
        self.status: int | None = None
        self.may_finish = may_finish
        """Whether exiting with status 0 before it is stopped is part of its job."""
        self._pending = b""
        self._lines: list[str] = []
        with self.log.open("w") as log:
            self.process = subprocess.Popen(  # noqa: S603 - our own executables, fixed argv
                list(argv),
                env=env,
                stdout=subprocess.PIPE if pipe else log,
                stderr=log,
                bufsize=0,
            )

    def __enter__(self) -> Self:
        """The running child."""
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc_value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        """Stop the child."""
        self.stop()

    def _read(self) -> None:
        """Take what stdout holds now into timed lines (raw reads: a buffer could hide one)."""
        stream = self.process.stdout
        if stream is None:
            return
        while select.select([stream], [], [], 0.0)[0]:
            chunk = os.read(stream.fileno(), 4096)
            if not chunk:
                return
            *complete, self._pending = (self._pending + chunk).split(b"\n")
            self._lines += [line.decode(errors="replace").strip() for line in complete]

    def wait_for_line(
        self, word: str, deadline: float, stop: StopFlag, watch: Sequence[Child] = ()
    ) -> str:
        """Block until the child prints a line that is ``word`` or starts with ``word`` + space.

        Parameters
        ----------
        word : str
            The first word of the line.
        deadline : float
            ``time.monotonic()`` by which it must come, s.
        stop : StopFlag
            Polled while waiting.
        watch : sequence of Child
            Children that must not fail meanwhile.

        Returns
        -------
        str
            The line.

        Raises
        ------
        BringupError
            The child (or one of ``watch``) ended first, or the deadline passed.
        Interrupted
            A stop signal arrived.

        """
        while True:
            self._read()
            for k, line in enumerate(self._lines):
                if line.split(" ", 1)[0] == word:
                    del self._lines[: k + 1]
                    return line
            stop.check()
            for child in (self, *watch):
                child.check_running()
            if time.monotonic() > deadline:
                msg = f"{self.name}: did not report {word!r} in time{self.tail()}"
                raise BringupError(msg)
            stream = self.process.stdout
            select.select([stream] if stream is not None else [], [], [], POLL_S)

    def check_running(self) -> None:
        """Raise :class:`BringupError` if the child has failed (or, unless it may, finished)."""
        if (status := self.process.poll()) is not None and (status != 0 or not self.may_finish):
            self.status = status
            msg = f"{self.name}: exited with status {status} during the run{self.tail()}"
            raise BringupError(msg)

    def stop(self) -> int:
        """SIGINT, then the exit status (SIGKILL if it does not stop in time)."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
        try:
            self.status = self.process.wait(timeout=STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.status = self.process.wait()
        if self.process.stdout is not None:
            self.process.stdout.close()
        return self.status

    def check_clean(self) -> None:
        """Raise :class:`BringupError` unless the child exited 0 without a traceback."""
        if self.status != 0 or "Traceback" in self.log.read_text(errors="replace"):
            msg = f"{self.name}: exit status {self.status}{self.tail()}"
            raise BringupError(msg)

    def tail(self, lines: int = 15) -> str:
        """The end of the log, for error messages."""
        text = (
            self.log.read_text(errors="replace").splitlines()[-lines:] if self.log.exists() else []
        )
        return ("\n  " + "\n  ".join(text)) if text else ""


class Launch:
    """The node processes of one run: started one by one, stopped in reverse order on exit.

    Leaving the ``with`` block stops every child started so far (the first
    started is stopped last), whatever happened inside it.
    """

    def __init__(self, env: dict[str, str], log_dir: Path) -> None:
        self.env = env
        self.log_dir = log_dir
        self.children: list[Child] = []
        self._stack = ExitStack()

    def start(
        self,
        name: str,
        values: dict[str, ParameterValue] | None = None,
        *,
        may_finish: bool = False,
    ) -> Child:
        """Start executable ``name`` with parameters ``values`` (stdout piped for the recorder)."""
        argv = [executable(name), *_ros_args(values or {})]
        return self.add(name, argv, pipe=name == "recorder_node", may_finish=may_finish)

    def start_with_params_file(
        self, name: str, node: str, values: dict[str, ParameterValue]
    ) -> Child:
        """Start executable ``name`` with its parameters in a params-file for ``node``."""
        params = write_params_file(self.log_dir / f"{name}.yaml", node, values)
        return self.add(name, [executable(name), "--ros-args", "--params-file", str(params)])

    def add(
        self, name: str, argv: Sequence[str], *, pipe: bool = False, may_finish: bool = False
    ) -> Child:
        """Start ``argv`` as child ``name`` (its stdout piped with ``pipe``)."""
        child = self._stack.enter_context(
            Child(name, argv, self.env, self.log_dir, pipe=pipe, may_finish=may_finish)
        )
        self.children.append(child)
        return child

    def __enter__(self) -> Self:
        """The launch, with no child yet."""
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc_value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        """Stop every child, the last started first."""
        self._stack.close()
