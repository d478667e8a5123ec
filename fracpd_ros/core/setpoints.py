"""Set-point laws: the trapezoidal speed law of Section 6 and a step."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple, Protocol

import numpy as np
import numpy.typing as npt

from fracpd_ros.core import checks

if TYPE_CHECKING:
    from fracpd_ros.aliases import FloatArray

ALPHA_RANGE = (0.0, 0.5)


class SetPointSample(NamedTuple):
    """Set-point at given times: θ_r in rad, ω_r in rad/s, θ̈_r in rad/s²."""

    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray


class Onset(NamedTuple):
    """One piece ``amplitude · (t − time)^degree / degree! · 1(t − time)`` of r(t).

    Its Laplace transform is ``amplitude · e^{−s·time} / s^{degree+1}``, which is
    what the continuous-time simulation inverts.
    """

    time_s: float
    amplitude: float
    degree: int


class SetPoint(Protocol):
    """A position set-point r(t) that is a finite sum of polynomial onsets."""

    @property
    def duration_s(self) -> float:
        """Time after the start at which r(t) stops changing, in s."""
        ...

    def sample(self, time_s: npt.ArrayLike) -> SetPointSample:
        """θ_r, ω_r and θ̈_r at the given times (s)."""
        ...

    def onsets(self) -> tuple[Onset, ...]:
        """r(t) as a sum of shifted polynomial onsets (for the Laplace-domain CTS)."""
        ...


def _sample_onsets(onsets: tuple[Onset, ...], time_s: npt.ArrayLike) -> SetPointSample:
    """Evaluate Σ a (t−t_i)^k/k! and its two derivatives."""
    t = np.asarray(time_s, dtype=np.float64)
    position = np.zeros_like(t)
    velocity = np.zeros_like(t)
    acceleration = np.zeros_like(t)
    for onset in onsets:
        tau = np.maximum(t - onset.time_s, 0.0)
        on = (t >= onset.time_s).astype(np.float64)
        a = onset.amplitude
        if onset.degree == 0:
            position += a * on
        elif onset.degree == 1:
            position += a * tau
            velocity += a * on
        else:
            position += a * tau**2 / 2.0
            velocity += a * tau
            acceleration += a * on
    return SetPointSample(position, velocity, acceleration)


@dataclass(frozen=True, slots=True)
class TrapezoidalProfile:
    """Trapezoidal speed law (Section 6): accelerate, cruise, decelerate.

    Parameters
    ----------
    alpha : float
        Fraction of the duration spent accelerating (and decelerating), in (0, 0.5).
    duration_s : float
        Total duration t_fin in s, > 0.
    displacement_rad : float
        Total rotation θ_r in rad, finite (may be negative).
    start_time_s : float
        When the motion starts, s.
    start_position_rad : float
        Position before the motion, rad.

    """

    alpha: float = 0.2
    duration_s: float = 1.0
    displacement_rad: float = 80.0
    start_time_s: float = 0.0
    start_position_rad: float = 0.0

    def __post_init__(self) -> None:
        """Check every field."""
        checks.in_range("alpha", self.alpha, *ALPHA_RANGE, low_open=True, high_open=True)
        checks.positive("duration_s", self.duration_s)
        checks.finite("displacement_rad", self.displacement_rad)
        checks.finite("start_time_s", self.start_time_s)
        checks.finite("start_position_rad", self.start_position_rad)

    @property
    def peak_acceleration(self) -> float:
        """|θ̈_r| during the ramps: θ_r / (α (1−α) t_fin²), rad/s²."""
        return self.displacement_rad / (self.alpha * (1.0 - self.alpha) * self.duration_s**2)

    @property
    def cruise_velocity(self) -> float:
        """ω_r during the constant-speed phase: θ_r / ((1−α) t_fin), rad/s."""
        return self.displacement_rad / ((1.0 - self.alpha) * self.duration_s)

    def onsets(self) -> tuple[Onset, ...]:
        """Four acceleration steps: +A at 0, −A at αT, −A at (1−α)T, +A at T."""
        a = self.peak_acceleration
        t0, t = self.start_time_s, self.duration_s
        pieces = (
            Onset(t0, a, 2),
            Onset(t0 + self.alpha * t, -a, 2),
            Onset(t0 + (1.0 - self.alpha) * t, -a, 2),
            Onset(t0 + t, a, 2),
        )
        if self.start_position_rad == 0.0:
            return pieces
        return (Onset(-np.inf, self.start_position_rad, 0), *pieces)

    def sample(self, time_s: npt.ArrayLike) -> SetPointSample:
        """θ_r, ω_r, θ̈_r at ``time_s``; constant before the start and after the end."""
        return _sample_onsets(self.onsets(), time_s)


@dataclass(frozen=True, slots=True)
class StepSetPoint:
    """Position step of ``amplitude_rad`` at ``time_s`` from ``start_position_rad``."""

    amplitude_rad: float = 1.0
    time_s: float = 0.0
    start_position_rad: float = 0.0

    def __post_init__(self) -> None:
        """Check every field."""
        checks.finite("amplitude_rad", self.amplitude_rad)
        checks.finite("time_s", self.time_s)
        checks.finite("start_position_rad", self.start_position_rad)

    @property
    def duration_s(self) -> float:
        """A step is done the moment it happens."""
        return 0.0

    def onsets(self) -> tuple[Onset, ...]:
        """One degree-0 onset (plus the starting offset, if any)."""
        step = (Onset(self.time_s, self.amplitude_rad, 0),)
        if self.start_position_rad == 0.0:
            return step
        return (Onset(-np.inf, self.start_position_rad, 0), *step)

    def sample(self, time_s: npt.ArrayLike) -> SetPointSample:
        """θ_r, ω_r = 0, θ̈_r = 0 (the impulses at the step are not sampled)."""
        return _sample_onsets(self.onsets(), time_s)
