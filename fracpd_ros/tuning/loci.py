"""Equal-overshoot loci (Section 5, Figures 7–8) and the gain tuner built on them.

Along a locus one parameter is fixed (μ for PD^μ, ψ for PDD^{1/2}) and the
other (φ, resp. ζ; ζ for PD) is solved so that the exact-CTS step overshoot
(:func:`fracpd_ros.core.step_metrics`) equals a target. The free parameter is
scanned over [0, maximum], the first sign change of overshoot − target is
bracketed, and the bracket is refined by the Illinois variant of regula falsi,
all problems at once with the batched evaluator.

The paper's tables state "13.5 %"; PD with ζ = 1 has 13.53 % (e^{−2}), and the
printed sets have 13.48–13.73 % under the exact CTS (mean 13.61 %; the paper
simulated with the FOTF toolbox). Solving at 13.61 % reproduces all ten sets
of Tables 1–2 within 1.3 % on φ and ζ; at 13.53 % ("as PD with ζ = 1") nine
within 1.6 % and a′ (μ = 0.8) at +2.2 %; at 13.5 % a′ at +2.6 %.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Final

import numpy as np

from fracpd_ros.core import CoreError, Law, StepMetrics, Tuning, step_metrics
from fracpd_ros.tuning.errors import TuningError
from fracpd_ros.tuning.evaluation import evaluate

if TYPE_CHECKING:
    from collections.abc import Sequence

    from fracpd_ros.aliases import BoolArray, FloatArray
    from fracpd_ros.tuning.maps import StepMap


FREE: Final = {Law.PD: "zeta", Law.PD_MU: "phi", Law.PDD_HALF: "zeta"}
"""The parameter each law's tuner solves for."""
FIXED: Final = {Law.PD: None, Law.PD_MU: "mu", Law.PDD_HALF: "psi"}
"""The parameter the user fixes (none for PD)."""
SEARCH_MAX: Final = {"phi": 8.0, "zeta": 2.0}
"""Default upper end of the free parameter's search: the paper's map ranges."""
FIXED_RANGE: Final = {"mu": (0.0, 2.0), "psi": (0.0, np.inf)}
PD_EQUIVALENT_ZETAS: Final = (0.6, 0.8, 1.0, 1.2, 1.4)
"""The loci of Figures 7–8: overshoot equal to PD with these ζ."""
SCAN_POINTS = 81
"""Free-parameter values scanned to bracket the root."""
_UNSTABLE_OVERSHOOT_PCT = 100.0
"""Stands in for an unstable point inside a bracket (no damping: 100 %)."""
_X_TOL = 1e-7
_F_TOL_PCT = 1e-9
_MAX_ITERATIONS = 60


def check_overshoot(pct: float) -> float:
    """``pct`` if it is a finite overshoot in (0, 100) %, else a :class:`TuningError`."""
    if not (np.isfinite(pct) and 0.0 < pct < 100.0):  # noqa: PLR2004
        msg = f"overshoot={pct!r} %: must be in (0, 100) %"
        raise TuningError(msg)
    return float(pct)


def pd_overshoot_pct(zeta: float) -> float:
    """Step overshoot in % of PD with damping ratio ζ > 0 (exact CTS, e^{−2}·100 at ζ = 1)."""
    if not (np.isfinite(zeta) and zeta > 0.0):
        msg = f"as-PD zeta={zeta!r}: must be finite and > 0 (PD with zeta = 0 is undamped)"
        raise TuningError(msg)
    return step_metrics(Tuning.pd(zeta)).overshoot_pct


def tuning_for(law: Law, fixed: float | None, free: float) -> Tuning:
    """The dimensionless set of ``law`` with its fixed and free parameter."""
    values = {FREE[law]: free}
    name = FIXED[law]
    if name is not None and fixed is not None:
        values[name] = fixed
    try:
        return Tuning(law, **values)
    except CoreError as exc:
        raise TuningError(str(exc)) from exc


def _check_fixed(law: Law, fixed: float | None) -> float | None:
    name = FIXED[law]
    if name is None:
        if fixed is not None:
            msg = f"law {law.value} has no fixed parameter; got {fixed!r}"
            raise TuningError(msg)
        return None
    low, high = FIXED_RANGE[name]
    if fixed is None or not (np.isfinite(fixed) and low <= fixed <= high):
        msg = f"{name}={fixed!r}: law {law.value} needs {name} in [{low:g}, {high:g}]"
        raise TuningError(msg)
    return float(fixed)


def _search_grid(law: Law, search_max: float | None) -> FloatArray:
    name = FREE[law]
    high = SEARCH_MAX[name] if search_max is None else search_max
    if not (np.isfinite(high) and high > 0.0):
        msg = f"search maximum for {name}={high!r}: must be finite and > 0"
        raise TuningError(msg)
    return np.linspace(0.0, high, SCAN_POINTS)


def _overshoots(
    law: Law, fixed: Sequence[float | None], free: FloatArray, workers: int
) -> tuple[FloatArray, BoolArray]:
    """Exact-CTS overshoot (%) and stability of each (fixed, free) pair."""
    tunings = [tuning_for(law, f, float(x)) for f, x in zip(fixed, free, strict=True)]
    metrics = evaluate(tunings, workers=workers)
    return metrics.overshoot_pct, metrics.stable


@dataclass(frozen=True)
class Brackets:
    """Per problem: the first scan interval over which overshoot − target changes sign.

    Attributes
    ----------
    low, high : numpy.ndarray
        Interval ends in the free parameter (NaN where there is none).
    f_low, f_high : numpy.ndarray
        Overshoot − target at the ends, in percentage points.
    nearest_pct, nearest_free : numpy.ndarray
        The scanned stable overshoot closest to the target, and where.
    reachable_min_pct, reachable_max_pct : numpy.ndarray
        The range of the scanned stable overshoots.

    """

    low: FloatArray
    high: FloatArray
    f_low: FloatArray
    f_high: FloatArray
    nearest_pct: FloatArray
    nearest_free: FloatArray
    reachable_min_pct: FloatArray
    reachable_max_pct: FloatArray

    @property
    def found(self) -> BoolArray:
        """Problems with a bracket."""
        return np.asarray(np.isfinite(self.low), dtype=bool)


def bracket(free: FloatArray, overshoot: FloatArray, targets: FloatArray) -> Brackets:
    """The first sign change of overshoot − target along each row.

    Parameters
    ----------
    free : numpy.ndarray
        Scanned free-parameter values, increasing, shape ``(S,)``.
    overshoot : numpy.ndarray
        Overshoot in % per problem and scan value, NaN where unstable, ``(P, S)``.
    targets : numpy.ndarray
        Target overshoot in % per problem, ``(P,)``.

    """
    f = overshoot - targets[:, None]
    valid = np.isfinite(f)
    change = valid[:, :-1] & valid[:, 1:] & (np.sign(f[:, :-1]) != np.sign(f[:, 1:]))
    # A scan value exactly on target is its own bracket.
    change |= valid[:, :-1] & (f[:, :-1] == 0.0)
    rows = np.arange(f.shape[0])
    k = np.argmax(change, axis=1)
    found = change[rows, k]
    distance = np.where(valid, np.abs(f), np.inf)
    nearest = np.argmin(distance, axis=1)
    any_valid = np.any(valid, axis=1)
    low_pct = np.min(np.where(valid, overshoot, np.inf), axis=1)
    high_pct = np.max(np.where(valid, overshoot, -np.inf), axis=1)
    return Brackets(
        low=np.where(found, free[k], np.nan),
        high=np.where(found, free[np.minimum(k + 1, free.size - 1)], np.nan),
        f_low=np.where(found, f[rows, k], np.nan),
        f_high=np.where(found, f[rows, np.minimum(k + 1, free.size - 1)], np.nan),
        nearest_pct=np.where(any_valid, overshoot[rows, nearest], np.nan),
        nearest_free=np.where(any_valid, free[nearest], np.nan),
        reachable_min_pct=np.where(any_valid, low_pct, np.nan),
        reachable_max_pct=np.where(any_valid, high_pct, np.nan),
    )


def refine(
    law: Law,
    fixed: Sequence[float | None],
    targets: FloatArray,
    brackets: Brackets,
    *,
    workers: int = 1,
) -> FloatArray:
    """Solve overshoot(fixed, free) = target inside each bracket (Illinois regula falsi).

    Returns the free parameter per problem, NaN where there is no bracket.
    """
    low, high = brackets.low.copy(), brackets.high.copy()
    f_low, f_high = brackets.f_low.copy(), brackets.f_high.copy()
    solution = np.where(f_low == 0.0, low, np.nan)
    kept = np.zeros(low.size, dtype=np.int8)  # +1: low end kept last time, −1: high end
    for _ in range(_MAX_ITERATIONS):
        active = np.flatnonzero(np.isfinite(low) & np.isnan(solution))
        if active.size == 0:
            break
        a, b, fa, fb = low[active], high[active], f_low[active], f_high[active]
        x = np.clip(b - fb * (b - a) / (fb - fa), a, b)
        overshoot, stable = _overshoots(law, [fixed[i] for i in active.tolist()], x, workers)
        fx = np.where(stable, overshoot, _UNSTABLE_OVERSHOOT_PCT) - targets[active]
        replace_low = np.sign(fx) == np.sign(fa)
        # Illinois: halve the end value that survives a second time in a row.
        low[active] = np.where(replace_low, x, a)
        f_low[active] = np.where(replace_low, fx, np.where(kept[active] == 1, fa / 2.0, fa))
        high[active] = np.where(replace_low, b, x)
        f_high[active] = np.where(replace_low, np.where(kept[active] == -1, fb / 2.0, fb), fx)
        kept[active] = np.where(replace_low, -1, 1)
        done = (np.abs(fx) <= _F_TOL_PCT) | (
            high[active] - low[active] <= _X_TOL * np.maximum(1.0, x)
        )
        solution[active[done]] = x[done]
    return solution


@dataclass(frozen=True)
class Locus:
    """One equal-overshoot locus: the free parameter per fixed value.

    Attributes
    ----------
    law : Law
        ``pd_mu`` (fixed μ, free φ) or ``pdd_half`` (fixed ψ, free ζ).
    pd_zeta : float
        The locus has the overshoot of PD with this ζ.
    target_pct : float
        That overshoot, %.
    fixed, free : numpy.ndarray
        μ or ψ, and the solved φ or ζ (NaN where the target is out of reach).

    """

    law: Law
    pd_zeta: float
    target_pct: float
    fixed: FloatArray
    free: FloatArray


def equal_overshoot_loci(
    step_map: StepMap,
    pd_zetas: Sequence[float] = PD_EQUIVALENT_ZETAS,
    *,
    workers: int = 1,
) -> list[Locus]:
    """Figures 7–8: loci of overshoot equal to PD with each ζ, solved on the map's grid.

    The map's overshoot brackets each root along the free axis; the roots are
    then refined on the exact CTS.
    """
    grid = step_map.grid
    if grid.law is Law.PD_MU:
        fixed_axis, free_axis, overshoot = grid.first, grid.second, step_map.overshoot_pct
    else:
        fixed_axis, free_axis, overshoot = grid.second, grid.first, step_map.overshoot_pct.T
    targets = np.array([pd_overshoot_pct(z) for z in pd_zetas])
    # Fixed-value-major, so the problems that share μ (one set of orders) batch together.
    problem_targets = np.tile(targets, fixed_axis.size)
    problem_fixed = np.repeat(fixed_axis, targets.size)
    found = bracket(free_axis, np.repeat(overshoot, targets.size, axis=0), problem_targets)
    free = (
        refine(grid.law, [float(v) for v in problem_fixed], problem_targets, found, workers=workers)
        .reshape(fixed_axis.size, targets.size)
        .T
    )
    return [
        Locus(grid.law, float(z), float(t), fixed_axis, row)
        for z, t, row in zip(pd_zetas, targets, free, strict=True)
    ]


@dataclass(frozen=True)
class TunedSet:
    """A dimensionless set from the tuner, with its exact step indexes.

    Attributes
    ----------
    tuning : Tuning
        The set (law, μ/ψ as given, φ/ζ solved or given).
    target_pct : float or None
        The overshoot that was asked for, % (None if the set was given in full).
    metrics : StepMetrics
        Exact-CTS step indexes of ``tuning`` (:func:`fracpd_ros.core.step_metrics`).

    """

    tuning: Tuning
    target_pct: float | None
    metrics: StepMetrics


def tune(  # noqa: PLR0913 - law, its two parameters, the target and the search are the input
    law: Law | str,
    *,
    fixed: float | None = None,
    free: float | None = None,
    target_pct: float | None = None,
    search_max: float | None = None,
    workers: int = 1,
) -> TunedSet:
    """The dimensionless set of ``law`` with a given or solved free parameter.

    Parameters
    ----------
    law : Law or str
        ``pd`` (free ζ), ``pd_mu`` (fixed μ, free φ) or ``pdd_half`` (fixed ψ, free ζ).
    fixed : float, optional
        μ in [0, 2] or ψ >= 0; required for ``pd_mu`` and ``pdd_half``.
    free : float, optional
        φ or ζ >= 0, to take the set as given (then no ``target_pct``).
    target_pct : float, optional
        Step overshoot to meet, in (0, 100) %.
    search_max : float, optional
        Upper end of the free parameter's search (default :data:`SEARCH_MAX`).
    workers : int
        Processes for the scan.

    Raises
    ------
    TuningError
        Bad input, or a target that no set on the locus meets (the message
        names the nearest reachable overshoot and where it is reached).

    """
    try:
        checked_law = Law(law)
    except ValueError as exc:
        msg = f"law={law!r}: must be one of {', '.join(m.value for m in Law)}"
        raise TuningError(msg) from exc
    fixed = _check_fixed(checked_law, fixed)
    name = FREE[checked_law]
    if free is not None and target_pct is None:
        tuning = tuning_for(checked_law, fixed, free)
        return TunedSet(tuning, None, step_metrics(tuning))
    if free is not None or target_pct is None:
        msg = f"give either {name} or a target overshoot, not both or neither"
        raise TuningError(msg)
    target = check_overshoot(target_pct)
    scan = _search_grid(checked_law, search_max)
    overshoot, stable = _overshoots(checked_law, [fixed] * scan.size, scan, workers)
    found = bracket(scan, np.where(stable, overshoot, np.nan)[None, :], np.array([target]))
    where = f" with {FIXED[checked_law]} = {fixed:g}" if fixed is not None else ""
    if np.isnan(found.nearest_pct[0]):
        msg = f"no {checked_law.value} set{where} and {name} in [0, {scan[-1]:g}] is stable"
        raise TuningError(msg)
    if not found.found[0]:
        msg = (
            f"overshoot {target:g} % is out of reach for {checked_law.value}{where} and "
            f"{name} in [0, {scan[-1]:g}]: the stable sets reach "
            f"{found.reachable_min_pct[0]:.4g}–{found.reachable_max_pct[0]:.4g} %; the nearest "
            f"reachable value is {found.nearest_pct[0]:.4g} % "
            f"at {name} = {found.nearest_free[0]:.4g}"
        )
        raise TuningError(msg)
    solution = refine(checked_law, [fixed], np.array([target]), found, workers=1)
    tuning = tuning_for(checked_law, fixed, float(solution[0]))
    return TunedSet(tuning, target, step_metrics(tuning))
