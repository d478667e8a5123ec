"""The paper's step-index maps (Section 5, Figures 3–6) over (μ, φ) and (ζ, ψ).

A map holds, for each grid point, the settling time, rise time, overshoot and
settling energy of the unit step (the definitions of
:func:`fracpd_ros.core.step_metrics`, exact CTS). A point that is not stable
gets NaN in all four and ``stable`` False; a stable point that does not stay in
the 2 % band within the horizon gets NaN settling time and energy and
``settled`` False (its rise time and overshoot are still defined).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

import numpy as np
import numpy.typing as npt

from fracpd_ros.core import CoreError, Law, Tuning
from fracpd_ros.tuning.errors import TuningError
from fracpd_ros.tuning.evaluation import evaluate

if TYPE_CHECKING:
    from fracpd_ros.aliases import BoolArray, FloatArray
    from fracpd_ros.tuning.evaluation import Progress


AXES: Final = {Law.PD_MU: ("mu", "phi"), Law.PDD_HALF: ("zeta", "psi")}
"""The two dimensionless parameters of each mapped law (Eqs. 11–13), first and second axis."""
AXIS_MAX: Final = {"mu": 2.0, "phi": 8.0, "zeta": 2.0, "psi": 8.0}
"""The paper's ranges: μ, ζ ∈ [0, 2] and φ, ψ ∈ [0, 8]."""
PAPER_STEPS: Final = (0.01, 0.05)
"""The paper's steps on the first (μ, ζ) and second (φ, ψ) axis."""
INDEXES: Final = ("settling_time", "rise_time", "overshoot_pct", "settling_energy")
_MASKS: Final = ("stable", "settled")
_DECIMALS = 12


def axis_values(name: str, step: float) -> FloatArray:
    """0, step, 2·step, … up to the paper's maximum of axis ``name``.

    Parameters
    ----------
    name : str
        ``mu``, ``phi``, ``zeta`` or ``psi``.
    step : float
        Spacing, in (0, maximum].

    """
    high = AXIS_MAX[name]
    if not (np.isfinite(step) and 0.0 < step <= high):
        msg = f"{name} step={step!r}: must be in (0, {high:g}] (an empty grid otherwise)"
        raise TuningError(msg)
    count = int(np.floor(high / step + 1e-9)) + 1
    return np.round(np.arange(count) * step, _DECIMALS)


def mapped_law(value: Law | str) -> Law:
    """``value`` as a :class:`Law` that has a map, or a :class:`TuningError`."""
    law = next((m for m in AXES if m.value == value), None)
    if law is None:
        msg = f"law={value!r}: maps exist for {', '.join(m.value for m in AXES)}"
        raise TuningError(msg)
    return law


def _checked_axis(name: str, values: npt.ArrayLike) -> FloatArray:
    array = np.array(values, dtype=np.float64)
    if array.ndim != 1 or array.size == 0:
        msg = f"{name}: must be a non-empty one-dimensional grid, got shape {array.shape}"
        raise TuningError(msg)
    if not np.all(np.isfinite(array)) or np.any(array < 0.0):
        msg = f"{name}: grid values must be finite and >= 0"
        raise TuningError(msg)
    if np.any(np.diff(array) <= 0.0):
        msg = f"{name}: grid values must be strictly increasing"
        raise TuningError(msg)
    if name == "mu" and array[-1] > AXIS_MAX["mu"]:
        msg = f"mu: grid value {array[-1]!r} outside [0, 2]"
        raise TuningError(msg)
    array.flags.writeable = False
    return array


@dataclass(frozen=True)
class MapGrid:
    """A rectangular grid of one law's two dimensionless parameters.

    Parameters
    ----------
    law : Law
        ``pd_mu`` (axes μ, φ of Eq. 16) or ``pdd_half`` (axes ζ, ψ of Eq. 17).
    first : numpy.ndarray
        μ or ζ values, non-empty, increasing, >= 0, shape ``(n1,)``.
    second : numpy.ndarray
        φ or ψ values, non-empty, increasing, >= 0, shape ``(n2,)``.

    """

    law: Law
    first: FloatArray
    second: FloatArray

    def __post_init__(self) -> None:
        """Check the law and both axes; freeze the axes."""
        law = mapped_law(self.law)
        object.__setattr__(self, "law", law)
        first_name, second_name = AXES[law]
        object.__setattr__(self, "first", _checked_axis(first_name, self.first))
        object.__setattr__(self, "second", _checked_axis(second_name, self.second))

    @classmethod
    def regular(
        cls, law: Law | str, first_step: float = PAPER_STEPS[0], second_step: float = PAPER_STEPS[1]
    ) -> MapGrid:
        """The paper's ranges at the given steps (the paper's own by default)."""
        checked = mapped_law(law)
        first_name, second_name = AXES[checked]
        return cls(
            checked, axis_values(first_name, first_step), axis_values(second_name, second_step)
        )

    @property
    def names(self) -> tuple[str, str]:
        """Parameter names of the first and second axis."""
        return AXES[self.law]

    @property
    def shape(self) -> tuple[int, int]:
        """(n1, n2)."""
        return (self.first.size, self.second.size)

    def tuning(self, first: float, second: float) -> Tuning:
        """The law's dimensionless set at one grid point."""
        try:
            return Tuning(self.law, **{self.names[0]: first, self.names[1]: second})
        except CoreError as exc:
            raise TuningError(str(exc)) from exc

    def tunings(self) -> list[Tuning]:
        """All grid points, first axis outermost (so each column shares its orders)."""
        return [self.tuning(float(a), float(b)) for a in self.first for b in self.second]


@dataclass(frozen=True)
class StepMap:
    """The four step indexes over a :class:`MapGrid`, each of shape ``grid.shape``.

    Attributes
    ----------
    grid : MapGrid
        Where the indexes were computed.
    settling_time, rise_time, overshoot_pct, settling_energy : numpy.ndarray
        Dimensionless settling time (2 %), rise time (10–90 %), overshoot in %
        and settling energy E_s,ad (Eq. 20, as in
        :func:`fracpd_ros.core.step_metrics`); NaN where undefined.
    stable, settled : numpy.ndarray
        Boolean masks: closed loop stable; response within 2 % before the horizon.
    elapsed_s : float
        Wall time the computation took, s.

    """

    grid: MapGrid
    settling_time: FloatArray
    rise_time: FloatArray
    overshoot_pct: FloatArray
    settling_energy: FloatArray
    stable: BoolArray
    settled: BoolArray
    elapsed_s: float = 0.0

    def __post_init__(self) -> None:
        """Check that every array has the grid's shape; freeze them."""
        for name in (*INDEXES, *_MASKS):
            dtype = bool if name in _MASKS else np.float64
            value = np.array(getattr(self, name), dtype=dtype)
            if value.shape != self.grid.shape:
                msg = f"{name}: shape {value.shape} does not match the grid {self.grid.shape}"
                raise TuningError(msg)
            value.flags.writeable = False
            object.__setattr__(self, name, value)

    @property
    def simulations_per_s(self) -> float:
        """Gain sets evaluated per second of wall time."""
        return self.stable.size / self.elapsed_s if self.elapsed_s > 0.0 else float("nan")

    def save(self, path: Path) -> None:
        """Write a ``.npz`` with the axes (under their names), indexes, masks and timing."""
        first_name, second_name = self.grid.names
        arrays: dict[str, Any] = {name: getattr(self, name) for name in (*INDEXES, *_MASKS)}
        arrays |= {first_name: self.grid.first, second_name: self.grid.second}
        arrays |= {
            "law": np.array(self.grid.law.value),
            "axes": np.array(self.grid.names),
            "elapsed_s": np.array(self.elapsed_s),
        }
        np.savez_compressed(path, **arrays)

    @classmethod
    def load(cls, path: Path) -> StepMap:
        """Read a map written by :meth:`save`."""
        with np.load(Path(path)) as data:
            first_name, second_name = (str(n) for n in data["axes"])
            grid = MapGrid(Law(str(data["law"])), data[first_name], data[second_name])
            return cls(
                grid,
                **{name: data[name] for name in (*INDEXES, *_MASKS)},
                elapsed_s=float(data["elapsed_s"]),
            )


def compute_map(grid: MapGrid, *, workers: int = 1, progress: Progress | None = None) -> StepMap:
    """Evaluate the step indexes at every point of ``grid`` (exact CTS, batched).

    Parameters
    ----------
    grid : MapGrid
        The law and its parameter grid.
    workers : int
        Worker processes, >= 1.
    progress : Progress, optional
        Advanced as columns finish.

    """
    started = time.perf_counter()
    metrics = evaluate(
        grid.tunings(), workers=workers, chunk_size=grid.second.size, progress=progress
    )
    return StepMap(
        grid,
        **{name: getattr(metrics, name).reshape(grid.shape) for name in (*INDEXES, *_MASKS)},
        elapsed_s=time.perf_counter() - started,
    )
