"""The paper's performance indexes: step response (Section 5) and tracking (Table 4)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from fracpd_ros.core import _checks
from fracpd_ros.core.errors import CoreError
from fracpd_ros.core.laplace import FractionalLoop
from fracpd_ros.core.simulation import SimulationResult, step_response

if TYPE_CHECKING:
    from fracpd_ros.core.gains import Tuning

FloatArray = npt.NDArray[np.float64]

SETTLING_BAND = 0.02
RISE_LOW, RISE_HIGH = 0.1, 0.9
STEP_GRID_AD = 0.01
"""Spacing of the dimensionless grid on which step indexes are located (then interpolated)."""
ENERGY_STEP_AD = 0.02
"""Step of the sample sum that defines E_s,ad for a step input (see :func:`step_metrics`)."""
STEP_HORIZON_AD = 60.0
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


def _first_crossing(t: FloatArray, y: FloatArray, level: float) -> float:
    above = np.nonzero(y >= level)[0]
    if above.size == 0 or above[0] == 0:
        return float("nan")
    k = int(above[0])
    return float(t[k - 1] + (level - y[k - 1]) * (t[k] - t[k - 1]) / (y[k] - y[k - 1]))


def _settling_time(t: FloatArray, y: FloatArray, band: float) -> float:
    outside = np.nonzero(np.abs(y - 1.0) > band)[0]
    if outside.size == 0:
        return 0.0
    k = int(outside[-1])
    if k + 1 >= t.size:
        return float("nan")
    # Interpolate where |y − 1| re-enters the band between samples k and k+1.
    d0, d1 = abs(y[k] - 1.0), abs(y[k + 1] - 1.0)
    return float(t[k] + (d0 - band) * (t[k + 1] - t[k]) / (d0 - d1))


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
    horizon = _checks.positive("horizon_ad", horizon_ad)
    stable = FractionalLoop(tuning.derivative_terms()).stable
    nan = float("nan")
    if not stable:
        return StepMetrics(nan, nan, nan, nan, stable=False, settled=False)
    t = np.arange(1, round(horizon / STEP_GRID_AD) + 1, dtype=np.float64) * STEP_GRID_AD
    y, torque_grid = step_response(tuning, t)
    stride = round(ENERGY_STEP_AD / STEP_GRID_AD)
    torque = torque_grid[stride - 1 :: stride]
    settling = _settling_time(t, y, SETTLING_BAND)
    settled = bool(np.isfinite(settling))
    return StepMetrics(
        settling_time=settling,
        rise_time=_first_crossing(t, y, RISE_HIGH) - _first_crossing(t, y, RISE_LOW),
        overshoot_pct=max(0.0, float(np.max(y)) - 1.0) * 100.0,
        settling_energy=float(ENERGY_STEP_AD * np.sum(torque**2)) if settled else nan,
        stable=True,
        settled=settled,
    )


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
        """The four values under the JSON keys ``e_max``, ``e_mean``, ``m_max``, ``e_s``."""
        return {"e_max": self.e_max, "e_mean": self.e_mean, "m_max": self.m_max, "e_s": self.e_s}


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
