"""The paper's performance indexes: step response (Section 5) and tracking (Table 4)."""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING, Final

import numpy as np
import numpy.typing as npt

from fracpd_ros.core import checks
from fracpd_ros.core.errors import CoreError
from fracpd_ros.core.laplace import FractionalLoop, LoopBatch, TermBatch
from fracpd_ros.core.simulation import SimulationResult, step_response, step_responses

if TYPE_CHECKING:
    from collections.abc import Sequence

    from fracpd_ros.aliases import BoolArray, FloatArray
    from fracpd_ros.core.gains import Tuning


SETTLING_BAND = 0.02
RISE_LOW, RISE_HIGH = 0.1, 0.9
STEP_GRID_AD = 0.01
"""Spacing of the dimensionless grid on which step indexes are located (then interpolated)."""
ENERGY_STEP_AD = 0.02
"""Step of the sample sum that defines E_s,ad for a step input (see :func:`step_metrics`)."""
STEP_HORIZON_AD = 60.0
_FLOAT_FIELDS = ("settling_time", "rise_time", "overshoot_pct", "settling_energy")
_TIME_TOL_S = 1e-9


@dataclass(frozen=True, slots=True)
class StepMetrics:
    """Dimensionless step-response indexes (Section 5); NaN where undefined.

    Attributes
    ----------
    settling_time : float
        Last time |θ_ad − 1| > 2 % (dimensionless, t_ad = ω_n t).
    rise_time : float
        From 10 % to 90 % of the final value, first crossings.
    overshoot_pct : float
        (max θ_ad − 1)·100, >= 0.
    settling_energy : float
        E_s,ad of Eq. 20 (definition in :func:`step_metrics`).
    stable : bool
        All closed-loop poles in the open left half-plane.
    settled : bool
        The response stays in the 2 % band before the horizon ends.

    """

    settling_time: float
    rise_time: float
    overshoot_pct: float
    settling_energy: float
    stable: bool
    settled: bool


@dataclass(frozen=True)
class StepMetricsBatch:
    """:class:`StepMetrics` of B gain sets as arrays of shape ``(B,)``; NaN where undefined.

    Attributes
    ----------
    settling_time, rise_time, overshoot_pct, settling_energy : numpy.ndarray
        As in :class:`StepMetrics`, float.
    stable, settled : numpy.ndarray
        As in :class:`StepMetrics`, bool.

    """

    settling_time: FloatArray
    rise_time: FloatArray
    overshoot_pct: FloatArray
    settling_energy: FloatArray
    stable: BoolArray
    settled: BoolArray

    def __post_init__(self) -> None:
        """Check that all six are one-dimensional of one length; freeze them."""
        size = np.asarray(self.settling_time).shape
        for name in _FLOAT_FIELDS:
            self._freeze(name, np.asarray(getattr(self, name), dtype=np.float64), size)
        for name in ("stable", "settled"):
            self._freeze(name, np.asarray(getattr(self, name), dtype=bool), size)

    def _freeze(self, name: str, value: npt.NDArray[np.generic], size: tuple[int, ...]) -> None:
        if value.ndim != 1 or value.shape != size:
            msg = f"{name}: shape {value.shape} does not match settling_time {size}"
            raise CoreError(msg)
        value = value.copy()
        value.flags.writeable = False
        object.__setattr__(self, name, value)

    def __len__(self) -> int:
        """Number of gain sets B."""
        return int(self.settling_time.size)

    @classmethod
    def concatenate(cls, batches: Sequence[StepMetricsBatch]) -> StepMetricsBatch:
        """The gain sets of ``batches`` one after the other."""
        if len(batches) == 0:
            msg = "batches: must hold at least one StepMetricsBatch"
            raise CoreError(msg)
        return cls(
            **{
                name: np.concatenate([getattr(b, name) for b in batches])
                for name in (*_FLOAT_FIELDS, "stable", "settled")
            }
        )

    def __getitem__(self, index: int) -> StepMetrics:
        """The indexes of gain set ``index``."""
        return StepMetrics(
            settling_time=float(self.settling_time[index]),
            rise_time=float(self.rise_time[index]),
            overshoot_pct=float(self.overshoot_pct[index]),
            settling_energy=float(self.settling_energy[index]),
            stable=bool(self.stable[index]),
            settled=bool(self.settled[index]),
        )


def _first_crossings(t: FloatArray, y: FloatArray, level: float) -> FloatArray:
    """Per row of y (B, N) sampled at ``t`` > 0: first time y >= ``level`` (interpolated), or NaN.

    For μ < 2 every closed loop here is strictly proper (relative degree 2 − μ
    or 1), so a step response starts from y(0) = 0: a crossing before ``t[0]``
    is interpolated from the origin (fast PD^μ with μ near 2 reaches 10 % within
    the first grid step). μ = 2 is never stable, so its indexes are not taken.
    """
    t = np.concatenate(([0.0], t))
    y = np.concatenate((np.zeros((y.shape[0], 1)), y), axis=1)
    above = y >= level
    rows = np.arange(y.shape[0])
    k = np.argmax(above, axis=1)
    found = above[rows, k]
    k = np.maximum(k, 1)
    y0, y1 = y[rows, k - 1], y[rows, k]
    with np.errstate(divide="ignore", invalid="ignore"):  # rows without a crossing
        crossing = t[k - 1] + (level - y0) * (t[k] - t[k - 1]) / (y1 - y0)
    return np.where(found, crossing, np.nan)


def _settling_times(t: FloatArray, y: FloatArray, band: float) -> FloatArray:
    """Per row of y (B, N): last time |y − 1| > ``band``, interpolated; NaN if still outside."""
    outside = np.abs(y - 1.0) > band
    rows = np.arange(y.shape[0])
    last = t.size - 1 - np.argmax(outside[:, ::-1], axis=1)
    k = np.minimum(last, t.size - 2)
    # Interpolate where |y − 1| re-enters the band between samples k and k+1.
    d0, d1 = np.abs(y[rows, k] - 1.0), np.abs(y[rows, k + 1] - 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):  # rows that never leave the band
        entry = t[k] + (d0 - band) * (t[k + 1] - t[k]) / (d0 - d1)
    inside_at_end = last + 1 < t.size
    return np.where(outside[rows, last], np.where(inside_at_end, entry, np.nan), 0.0)


def _step_grid(horizon_ad: float) -> FloatArray:
    return np.arange(1, round(horizon_ad / STEP_GRID_AD) + 1, dtype=np.float64) * STEP_GRID_AD


def _indexes(t: FloatArray, theta: FloatArray, torque: FloatArray) -> StepMetricsBatch:
    """Indexes of stable responses θ_ad, M_ad sampled on ``t`` = k·STEP_GRID_AD, rows (B, N)."""
    stride = round(ENERGY_STEP_AD / STEP_GRID_AD)
    settling = _settling_times(t, theta, SETTLING_BAND)
    settled = np.isfinite(settling)
    energy = ENERGY_STEP_AD * np.sum(torque[:, stride - 1 :: stride] ** 2, axis=1)
    rise = _first_crossings(t, theta, RISE_HIGH) - _first_crossings(t, theta, RISE_LOW)
    return StepMetricsBatch(
        settling_time=settling,
        rise_time=rise,
        overshoot_pct=np.maximum(0.0, np.max(theta, axis=1) - 1.0) * 100.0,
        settling_energy=np.where(settled, energy, np.nan),
        stable=np.ones(theta.shape[0], dtype=bool),
        settled=settled,
    )


def step_metrics(tuning: Tuning, horizon_ad: float = STEP_HORIZON_AD) -> StepMetrics:
    """Settling time, rise time, overshoot and settling energy of a unit step.

    Computed on the exact CTS response (no time stepping) sampled every
    ``STEP_GRID_AD``, with crossings interpolated linearly.

    The settling energy E_s,ad = ∫ M_ad² dt_ad (Eq. 20) is infinite in
    continuous time for a step (the D term gives a Dirac impulse at t = 0, and
    D^{1/2} of a step a t^{-1/2} singularity, whose square is not integrable),
    so it is defined as the sample sum h·Σ_{k>=1} M_ad(k h)² with
    h = ``ENERGY_STEP_AD`` = 0.02, which leaves out the t = 0 sample (and with
    it the impulse). This reproduces Table 2 within 2 %; Table 1's values for
    μ ≠ 1 depend more strongly on the step (their singularity is t^{-μ} or
    worse) and are reported side by side only.

    Parameters
    ----------
    tuning : Tuning
        Dimensionless law.
    horizon_ad : float
        Dimensionless simulated time, > 0.

    """
    horizon = checks.positive("horizon_ad", horizon_ad)
    stable = FractionalLoop(tuning.derivative_terms()).stable
    nan = float("nan")
    if not stable:
        return StepMetrics(nan, nan, nan, nan, stable=False, settled=False)
    t = _step_grid(horizon)
    y, torque_grid = step_response(tuning, t)
    return _indexes(t, y[np.newaxis], torque_grid[np.newaxis])[0]


_BATCH_ROWS = 128
"""Gain sets inverted together: bounds the (rows × contour nodes) work arrays."""


def step_metrics_batch(
    tunings: Sequence[Tuning], horizon_ad: float = STEP_HORIZON_AD
) -> StepMetricsBatch:
    """:func:`step_metrics` of many gain sets, batched over sets with the same orders.

    Same definitions, grid and horizon; the exact CTS responses come from
    :class:`~fracpd_ros.core.laplace.LoopBatch` (explicit poles at every sample,
    the smooth branch-cut remainder interpolated in ln t), which agree with
    :func:`step_metrics` within 1e-6 in θ_ad.

    Parameters
    ----------
    tunings : sequence of Tuning
        The gain sets, at least one; any mix of laws and orders.
    horizon_ad : float
        Dimensionless simulated time, > 0.

    """
    horizon = checks.positive("horizon_ad", horizon_ad)
    if len(tunings) == 0:
        msg = "tunings: must hold at least one Tuning"
        raise CoreError(msg)
    t = _step_grid(horizon)
    size = len(tunings)
    columns = {name: np.full(size, np.nan) for name in _FLOAT_FIELDS}
    stable = np.zeros(size, dtype=bool)
    settled = np.zeros(size, dtype=bool)
    groups: dict[tuple[float, ...], list[int]] = {}
    for i, tuning in enumerate(tunings):
        groups.setdefault(tuple(term.order for term in tuning.derivative_terms()), []).append(i)
    for orders, members in groups.items():
        for start in range(0, len(members), _BATCH_ROWS):
            rows = np.array(members[start : start + _BATCH_ROWS])
            gains = [[term.gain for term in tunings[i].derivative_terms()] for i in rows]
            loop = LoopBatch(TermBatch(orders, np.array(gains)))
            ok = loop.stable
            stable[rows] = ok
            if not np.any(ok):
                continue
            theta, torque = step_responses(loop.rows(ok), t)
            found = _indexes(t, theta, torque)
            for name in _FLOAT_FIELDS:
                columns[name][rows[ok]] = getattr(found, name)
            settled[rows[ok]] = found.settled
    return StepMetricsBatch(**columns, stable=stable, settled=settled)


TRACKING_COLUMNS: Final = MappingProxyType(
    {
        "e_max": "e_max [rad]",
        "e_mean": "e_mean [rad]",
        "m_max": "M*_max [Nm]",
        "e_s": "E_s [N2m2s]",
    }
)
"""Table 4's columns: the key of each :class:`TrackingMetrics` value and its label, with
Table 4's units (E_s: the sum of squared samples, printed "N²m²s")."""


@dataclass(frozen=True, slots=True)
class TrackingMetrics:
    """Table 4 indexes of a trajectory run.

    Attributes
    ----------
    e_max : float
        max |e_θ| over the run, rad.
    e_mean : float
        Mean of |e_θ| over the samples of the motion (0 <= t <= t_fin for the
        paper's trapezoid; the whole run for a step), rad.
    m_max : float
        max |M*_r| over the run, N·m.
    e_s : float
        Σ_k M*_r(t_k)² over the run's samples, N²·m²: the paper's Table 4
        "E_s [N²m²s]" equals ∫ M*_r² dt / Ts at Ts = 6 ms (sampled at Ts).

    """

    e_max: float
    e_mean: float
    m_max: float
    e_s: float

    def as_dict(self) -> dict[str, float]:
        """The four values under the JSON keys of :data:`TRACKING_COLUMNS`, in its order."""
        return {key: float(getattr(self, key)) for key in TRACKING_COLUMNS}


def tracking_metrics(result: SimulationResult) -> TrackingMetrics:
    """Table 4 indexes of a run sampled at a uniform step (see :class:`TrackingMetrics`)."""
    t = result.time_s
    if result.motion_end_s > result.motion_start_s:
        motion = (t >= result.motion_start_s - _TIME_TOL_S) & (
            t <= result.motion_end_s + _TIME_TOL_S
        )
    else:
        motion = np.ones_like(t, dtype=bool)  # a step: average over the whole run
    return tracking_metrics_from_series(result.error, result.command, motion)


def tracking_metrics_from_series(
    error: npt.ArrayLike, command: npt.ArrayLike, motion: npt.ArrayLike
) -> TrackingMetrics:
    """Table 4 indexes from sampled e_θ (rad), M*_r (N·m) and a motion-window mask."""
    e = np.abs(np.asarray(error, dtype=np.float64))
    m = np.asarray(command, dtype=np.float64)
    window = np.asarray(motion, dtype=bool)
    if e.shape != m.shape or e.shape != window.shape or e.ndim != 1 or e.size == 0:
        msg = f"error {e.shape}, command {m.shape}, motion {window.shape}: must be equal 1-D shapes"
        raise CoreError(msg)
    if not (np.all(np.isfinite(e)) and np.all(np.isfinite(m))):
        msg = "error, command: must all be finite"
        raise CoreError(msg)
    if not np.any(window):
        msg = "motion: selects no sample to average e_mean over"
        raise CoreError(msg)
    return TrackingMetrics(
        e_max=float(np.max(e)),
        e_mean=float(np.mean(e[window])),
        m_max=float(np.max(np.abs(m))),
        e_s=float(np.sum(m**2)),
    )
