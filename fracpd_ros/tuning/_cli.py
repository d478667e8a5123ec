"""What the tuning command-line tools share: a stderr progress bar, output checks."""

from __future__ import annotations

import sys
import time
from typing import TYPE_CHECKING, TextIO

from fracpd_ros.tuning.errors import TuningError

if TYPE_CHECKING:
    from pathlib import Path

_BAR_WIDTH = 30
_PLAIN_STEPS = 10
"""Without a terminal the bar prints one line per tenth of the work."""


class ProgressBar:
    """``label [#####-----]  45 % 14600/32361 sims  1450/s  ETA 12 s`` on ``stream``.

    On a terminal the line is redrawn in place; otherwise one line is printed
    at the start and at each tenth of the total, so logs stay short.

    Parameters
    ----------
    label : str
        What is being computed.
    total : int
        Number of simulations, >= 1.
    stream : TextIO, optional
        Where to draw (``sys.stderr`` by default).

    """

    def __init__(self, label: str, total: int, stream: TextIO | None = None) -> None:
        self._label = label
        self._total = max(1, total)
        self._stream = sys.stderr if stream is None else stream
        self._live = self._stream.isatty()
        self._done = 0
        self._printed_step = -1
        self._started = time.perf_counter()

    def advance(self, count: int) -> None:
        """Record ``count`` more finished simulations and redraw."""
        self._done = min(self._total, self._done + count)
        step = self._done * _PLAIN_STEPS // self._total
        if not self._live and step == self._printed_step:
            return
        self._printed_step = step
        elapsed = time.perf_counter() - self._started
        rate = self._done / elapsed if elapsed > 0.0 else 0.0
        eta = (self._total - self._done) / rate if rate > 0.0 else float("nan")
        filled = _BAR_WIDTH * self._done // self._total
        line = (
            f"{self._label} [{'#' * filled}{'-' * (_BAR_WIDTH - filled)}] "
            f"{100 * self._done // self._total:3d} % {self._done}/{self._total} sims "
            f"{rate:6.0f}/s ETA {eta:4.0f} s"
        )
        self._stream.write(f"\r{line}" if self._live else f"{line}\n")
        self._stream.flush()

    def close(self) -> None:
        """End the bar's line."""
        if self._live:
            self._stream.write("\n")
            self._stream.flush()


def output_dir(path: Path, flag: str = "--out") -> Path:
    """``path`` as an existing directory (created if missing).

    Raises
    ------
    TuningError
        ``path`` is a file (named with ``flag``).
    OSError
        The directory cannot be created.

    """
    if path.exists() and not path.is_dir():
        msg = f"{flag} {path}: exists and is not a directory"
        raise TuningError(msg)
    path.mkdir(parents=True, exist_ok=True)
    return path


def fail(prog: str, message: str, code: int = 2) -> int:
    """Print ``prog: message`` to stderr and return the exit status."""
    print(f"{prog}: {message}", file=sys.stderr)
    return code
