"""Grünwald–Letnikov fractional derivative with short memory (Eqs. 2–4)."""

from __future__ import annotations

import operator
from collections import deque
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from fracpd_ros.core import checks
from fracpd_ros.core.errors import CoreError

if TYPE_CHECKING:
    from fracpd_ros.aliases import FloatArray

MAX_ORDER = 2.0


def gl_weights(order: float, memory: int) -> FloatArray:
    """Grünwald–Letnikov binomial weights w_0 … w_{n-1} (Eq. 3).

    w_0 = 1 and w_j = (1 - (α + 1)/j) · w_{j-1}.

    Parameters
    ----------
    order : float
        Derivative order α, in [0, 2].
    memory : int
        Number of weights n (samples in the filter), >= 1.

    Returns
    -------
    numpy.ndarray
        Shape ``(memory,)``; multiply by ``sample_time_s ** -order`` for Eq. 2.

    """
    alpha = checks.in_range("order", order, 0.0, MAX_ORDER)
    n = checks.count("memory", memory)
    j = np.arange(1, n, dtype=np.float64)
    return np.concatenate((np.ones(1), np.cumprod(1.0 - (alpha + 1.0) / j)))


def gl_dc_gain(order: float, memory: int, sample_time_s: float) -> float:
    """Static gain Σ w_j / Ts^α of the truncated filter (zero for full memory, α > 0).

    The short-memory filter does not reject a constant: a constant error e gives
    ``gl_dc_gain · e`` instead of the exact D^α e = 0 of a long-past step.
    """
    ts = checks.positive("sample_time_s", sample_time_s)
    return float(np.sum(gl_weights(order, memory)) / ts**order)


def gl_derivative(
    samples: npt.ArrayLike, order: float, memory: int, sample_time_s: float
) -> FloatArray:
    """Short-memory GL derivative of a whole sampled signal (Eqs. 2 and 4).

    Samples before the first one are taken as zero, as a filter started at rest.

    Parameters
    ----------
    samples : array_like
        Signal x_k at t = k·Ts, shape ``(N,)``.
    order : float
        Derivative order α, in [0, 2].
    memory : int
        Number of weights n in the sum, >= 1 (memory length L = n·Ts).
    sample_time_s : float
        Sampling time Ts in s, > 0.

    Returns
    -------
    numpy.ndarray
        D^α x at each sample, shape ``(N,)``, in units of x per s^α.

    """
    x = np.asarray(samples, dtype=np.float64)
    if x.ndim != 1:
        msg = f"samples: must be one-dimensional, got shape {x.shape}"
        raise CoreError(msg)
    if not np.all(np.isfinite(x)):
        msg = "samples: must all be finite"
        raise CoreError(msg)
    ts = checks.positive("sample_time_s", sample_time_s)
    w = gl_weights(order, memory)
    return np.asarray(np.convolve(x, w)[: x.size] / ts**order, dtype=np.float64)


_PYTHON_SUM_MAX_MEMORY = 16
"""Up to this n a deque and a Python sum beat numpy's per-call overhead (bench_controller)."""


class _DequeWindow:
    """Last n samples in a deque; the dot product is a Python sum (fast for small n)."""

    __slots__ = ("_samples", "_weights")

    def __init__(self, weights: FloatArray) -> None:
        self._weights = tuple(float(w) for w in weights)
        self._samples = deque([0.0] * weights.size, maxlen=weights.size)

    def push(self, sample: float) -> float:
        self._samples.appendleft(sample)
        return float(sum(map(operator.mul, self._weights, self._samples)))

    def values(self) -> FloatArray:
        return np.array(self._samples, dtype=np.float64)

    def load(self, values: FloatArray) -> None:
        self._samples.extend([0.0] * len(self._weights))
        self._samples.extendleft(reversed(values.tolist()))


class _ArrayWindow:
    """Last n samples newest-first in 2n slots filled towards the front.

    The window is always one contiguous slice, so a sample costs one numpy dot
    product; every n+1 samples the window is moved back.
    """

    __slots__ = ("_buffer", "_head", "_weights")

    def __init__(self, weights: FloatArray) -> None:
        self._weights = weights
        self._buffer = np.zeros(2 * weights.size)
        self._head = weights.size

    def push(self, sample: float) -> float:
        n = self._weights.size
        head = self._head - 1
        if head < 0:
            self._buffer[n + 1 :] = self._buffer[: n - 1]
            head = n
        self._buffer[head] = sample
        self._head = head
        return float(self._weights @ self._buffer[head : head + n])

    def values(self) -> FloatArray:
        return self._buffer[self._head : self._head + self._weights.size].copy()

    def load(self, values: FloatArray) -> None:
        n = self._weights.size
        self._buffer[:] = 0.0
        self._head = n
        self._buffer[n : n + values.size] = values


class GLFilter:
    """Stateful per-sample short-memory GL derivative (Eq. 2 truncated to n terms).

    Parameters
    ----------
    order : float
        Derivative order α, in [0, 2].
    memory : int
        Number of weights n, >= 1.
    sample_time_s : float
        Sampling time Ts in s, > 0.

    """

    __slots__ = ("_memory", "_order", "_sample_time_s", "_weights", "_window")

    def __init__(self, order: float, memory: int, sample_time_s: float) -> None:
        self._sample_time_s = checks.positive("sample_time_s", sample_time_s)
        self._order = checks.in_range("order", order, 0.0, MAX_ORDER)
        self._memory = checks.count("memory", memory)
        # Newest sample first, so the window lines up with w_0, w_1, ...
        self._weights = gl_weights(order, memory) / self._sample_time_s**self._order
        window = _DequeWindow if memory <= _PYTHON_SUM_MAX_MEMORY else _ArrayWindow
        self._window: _DequeWindow | _ArrayWindow = window(self._weights)

    @property
    def order(self) -> float:
        """Derivative order α."""
        return self._order

    @property
    def memory(self) -> int:
        """Number of weights n."""
        return self._memory

    @property
    def sample_time_s(self) -> float:
        """Sampling time Ts in s."""
        return self._sample_time_s

    @property
    def scaled_weights(self) -> FloatArray:
        """w_j / Ts^α, newest sample first; a read-only view."""
        view: FloatArray = self._weights.view()
        view.flags.writeable = False
        return view

    def history(self) -> FloatArray:
        """The last n inputs, newest first (a copy)."""
        return self._window.values()

    def update(self, sample: float) -> float:
        """Push one sample (assumed finite, checked by the caller) and return D^α x."""
        return self._window.push(sample)

    def reset(self, history: npt.ArrayLike | None = None) -> None:
        """Clear the memory, or load it from ``history`` (newest first, <= n values)."""
        values = np.zeros(0) if history is None else np.asarray(history, dtype=np.float64)
        if values.ndim != 1 or not np.all(np.isfinite(values)):
            msg = "history: must be a one-dimensional array of finite values"
            raise CoreError(msg)
        self._window.load(values[: self._memory])
