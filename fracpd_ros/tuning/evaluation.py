"""Step indexes of many gain sets, in chunks, optionally over worker processes."""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import TYPE_CHECKING, Protocol

from fracpd_ros.core import StepMetricsBatch, step_metrics_batch
from fracpd_ros.tuning.errors import TuningError

if TYPE_CHECKING:
    from collections.abc import Sequence

    from fracpd_ros.core import Tuning

CHUNK_SIZE = 161
"""Gain sets per task: one column of the paper's maps (φ or ψ from 0 to 8 in 0.05)."""


class Progress(Protocol):
    """Told how many gain sets have been evaluated since the last call."""

    def advance(self, count: int) -> None:
        """Record ``count`` more finished gain sets."""
        ...


def default_workers() -> int:
    """The CPUs this process may run on (at least 1)."""
    return max(1, len(os.sched_getaffinity(0)))


def positive_int(name: str, value: object) -> int:
    """``value`` if it is an integer >= 1, else a :class:`TuningError` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        msg = f"{name}={value!r}: must be an integer >= 1"
        raise TuningError(msg)
    return value


def evaluate(
    tunings: Sequence[Tuning],
    *,
    workers: int = 1,
    chunk_size: int = CHUNK_SIZE,
    progress: Progress | None = None,
) -> StepMetricsBatch:
    """:func:`~fracpd_ros.core.step_metrics_batch` of ``tunings``, chunk by chunk.

    Parameters
    ----------
    tunings : sequence of Tuning
        The gain sets, at least one.
    workers : int
        Processes to spread the chunks over (1: in this process).
    chunk_size : int
        Gain sets per chunk, >= 1; consecutive sets with equal orders batch best.
    progress : Progress, optional
        Advanced by each chunk's size as it finishes.

    Returns
    -------
    StepMetricsBatch
        In the order of ``tunings``.

    """
    if len(tunings) == 0:
        msg = "tunings: the grid is empty; give at least one gain set"
        raise TuningError(msg)
    workers = positive_int("workers", workers)
    chunk_size = positive_int("chunk_size", chunk_size)
    chunks = [list(tunings[i : i + chunk_size]) for i in range(0, len(tunings), chunk_size)]
    results: list[StepMetricsBatch | None] = [None] * len(chunks)
    if workers == 1 or len(chunks) == 1:
        for i, chunk in enumerate(chunks):
            results[i] = step_metrics_batch(chunk)
            if progress is not None:
                progress.advance(len(chunk))
    else:
        with ProcessPoolExecutor(max_workers=min(workers, len(chunks))) as pool:
            futures = {pool.submit(step_metrics_batch, chunk): i for i, chunk in enumerate(chunks)}
            for future in as_completed(futures):
                i = futures[future]
                results[i] = future.result()
                if progress is not None:
                    progress.advance(len(chunks[i]))
    return StepMetricsBatch.concatenate([r for r in results if r is not None])
