"""Rotor plant J θ̈ = M − K_f θ̇, discretised exactly under a zero-order hold."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from fracpd_ros.core import checks
from fracpd_ros.core.paper_setup import PAPER_FRICTION_KF, PAPER_INERTIA_KGM2

_SERIES_BELOW = 1e-8
"""Below this K_f h / J the ZOH coefficients use their series form."""


class RotorState(NamedTuple):
    """Rotor angle θ in rad and speed ω in rad/s."""

    position: float
    velocity: float


@dataclass(frozen=True, slots=True)
class RotorParameters:
    """Inertia and viscous friction of the rotor.

    Parameters
    ----------
    inertia_kgm2 : float
        J in kg·m², > 0 (paper: 1.04e-3).
    viscous_friction : float
        K_f in N·m·s/rad, >= 0 (paper: 1.45e-3).

    """

    inertia_kgm2: float = PAPER_INERTIA_KGM2
    viscous_friction: float = PAPER_FRICTION_KF

    def __post_init__(self) -> None:
        """Check every field."""
        checks.positive("inertia_kgm2", self.inertia_kgm2)
        checks.non_negative("viscous_friction", self.viscous_friction)


class ZOHCoefficients(NamedTuple):
    """x_{k+1} = A x_k + B u_k for x = (θ, ω), with A = [[1, a01], [0, a11]]."""

    a01: float
    a11: float
    b0: float
    b1: float


def zoh_coefficients(parameters: RotorParameters, step_s: float) -> ZOHCoefficients:
    """Exact ZOH discretisation of J θ̈ = M − K_f θ̇ over ``step_s`` seconds (Eq. 5 + friction).

    With a = K_f/J: ω⁺ = e^{−ah} ω + (1−e^{−ah})/K_f · M and
    θ⁺ = θ + (1−e^{−ah})/a · ω + (h − (1−e^{−ah})/a)/K_f · M;
    for K_f = 0 the limits h, 1, h²/(2J), h/J.
    """
    h = checks.positive("step_s", step_s)
    inertia = parameters.inertia_kgm2
    a = parameters.viscous_friction / inertia
    ah = a * h
    if ah < _SERIES_BELOW:
        # Series form avoids cancellation when friction is (nearly) zero.
        one_minus = h * (1.0 - ah / 2.0)
        return ZOHCoefficients(one_minus, 1.0 - ah, h * h / (2.0 * inertia), one_minus / inertia)
    decay = math.exp(-ah)
    a01 = -math.expm1(-ah) / a
    return ZOHCoefficients(a01, decay, (h - a01) / (a * inertia), a01 / inertia)


class RotorPlant:
    """The rotor advanced in exact ZOH steps of a fixed length.

    Parameters
    ----------
    parameters : RotorParameters
        J and K_f.
    step_s : float
        Length of one step in s (the torque is held constant over it).
    state : RotorState
        Initial angle and speed.

    """

    __slots__ = ("_coefficients", "_position", "_velocity")

    def __init__(
        self,
        parameters: RotorParameters,
        step_s: float,
        state: RotorState = RotorState(0.0, 0.0),  # noqa: B008 - immutable NamedTuple
    ) -> None:
        self._coefficients = zoh_coefficients(parameters, step_s)
        self._position = checks.finite("position", state.position)
        self._velocity = checks.finite("velocity", state.velocity)

    @property
    def state(self) -> RotorState:
        """Current angle and speed."""
        return RotorState(self._position, self._velocity)

    def step(self, torque_nm: float) -> RotorState:
        """Hold ``torque_nm`` for one step and return the new state."""
        torque = checks.finite("torque_nm", torque_nm)
        c = self._coefficients
        velocity = self._velocity
        self._position += c.a01 * velocity + c.b0 * torque
        self._velocity = c.a11 * velocity + c.b1 * torque
        return RotorState(self._position, self._velocity)
