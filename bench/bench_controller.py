"""Cost of one PDD^{1/2} controller update at n = 6, 60, 600 against a plain Python GL loop.

Run: ``.venv/bin/python bench/bench_controller.py``. Prints medians of many
timed batches, measured side by side in one run.
"""

from __future__ import annotations

import statistics
import time
from collections import deque
from typing import TYPE_CHECKING

from fracpd_ros.core import ControllerConfig, FractionalController, Gains, gl_weights

if TYPE_CHECKING:
    from collections.abc import Callable

BATCH = 2000
REPEATS = 51
GAINS = Gains.pdd_half(0.25, 0.03527, 0.127)
TS = 0.006


class NaivePDDHalf:
    """The straightforward form: a deque of past errors and a Python loop over Eq. 2."""

    def __init__(self, memory: int) -> None:
        self.weights = [w / TS**0.5 for w in gl_weights(0.5, memory)]
        self.errors: deque[float] = deque([0.0] * memory, maxlen=memory)

    def update(
        self, position_ref: float, velocity_ref: float, position: float, velocity: float
    ) -> float:
        """Same inputs and result as ``FractionalController.update(...).effort``."""
        error = position_ref - position
        self.errors.appendleft(error)
        half = 0.0
        for w, e in zip(self.weights, self.errors, strict=True):
            half += w * e
        return GAINS.kp * error + GAINS.kd * (velocity_ref - velocity) + GAINS.khd * half


def median_us(update: Callable[[float, float, float, float], object]) -> float:
    """Median over REPEATS batches of the time per call, in µs."""
    call = update
    samples = []
    for _ in range(REPEATS):
        start = time.perf_counter_ns()
        for k in range(BATCH):
            call(1.0, 0.5, 0.001 * k, 0.4)
        samples.append((time.perf_counter_ns() - start) / BATCH / 1000.0)
    return statistics.median(samples)


def main() -> None:
    """Print the table."""
    print(f"{'n':>5} {'fracpd_ros [us]':>16} {'python loop [us]':>17} {'ratio':>7}")
    for memory in (6, 60, 600):
        ours = FractionalController(ControllerConfig(GAINS, sample_time_s=TS, memory=memory))
        naive = NaivePDDHalf(memory)
        a = median_us(ours.update)
        b = median_us(naive.update)
        print(f"{memory:>5} {a:>16.2f} {b:>17.2f} {b / a:>6.1f}x")


if __name__ == "__main__":
    main()
