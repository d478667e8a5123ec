"""Type aliases shared across the package (one home for each)."""

from __future__ import annotations

from typing import TypeAlias

import numpy as np
import numpy.typing as npt

FloatArray: TypeAlias = npt.NDArray[np.float64]
"""Real values: times (s), angles (rad), torques (N·m), ..."""
ComplexArray: TypeAlias = npt.NDArray[np.complex128]
"""Points of the Laplace variable s, frequency responses."""
BoolArray: TypeAlias = npt.NDArray[np.bool_]
"""Masks and per-joint flags."""
IntArray: TypeAlias = npt.NDArray[np.int64]
"""Integers: nanosecond times, counters, indices."""

ParameterValue: TypeAlias = bool | int | float | str | tuple[str, ...]
"""A node parameter's value as the package handles it (string arrays as tuples)."""
