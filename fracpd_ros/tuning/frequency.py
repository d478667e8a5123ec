"""Frequency responses of the three laws, continuous and as implemented (Sections 2, 3, 7).

Continuous: C(jω) = K_p + K_d jω + K_hd (jω)^{1/2} or K_p + K_fd (jω)^μ
(Eqs. 9–10) on the rotor J s² θ = M*_r − K_f s θ with the compensation
M*_r = M + K_f,c s θ, i.e. the plant 1/(J s² + (K_f − K_f,c) s) (Eq. 5 when
K_f,c = K_f, as in the paper).

As implemented (:class:`fracpd_ros.core.FractionalController` at Ts, n on
:class:`fracpd_ros.core.RotorPlant`): the loop is broken at the law's torque M.
The rotor under a zero-order hold (:func:`fracpd_ros.core.zoh_coefficients`)
with the sampled compensation K_f,c ω_k gives the position and velocity
samples P_θ(z), P_ω(z); the fractional term is the short-memory GL filter
F(z) = Σ_{j<n} w_j z^{−j}/Ts^α (Eqs. 2–4), and the integer derivative comes
from the measured velocity (or, with ``derivative_source="difference"``, from
(1 − z^{−1})/Ts of the error). So L(z) = (K_p + K_frac F(z)) P_θ(z) + K_d P_ω(z)
at z = e^{jωTs} below the Nyquist frequency π/Ts, and the controller as the
sampled loop sees it is C(z) = L(z)/P_θ(z); without friction its velocity path
is the Tustin derivative (2/Ts)(z−1)/(z+1).

F(1) = Σ w_j/Ts^α (:func:`fracpd_ros.core.gl_dc_gain`) is not 0 for a
truncated filter: the fractional term adds the static stiffness
K_frac·F(1) to K_p.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from fracpd_ros.core import (
    ControllerConfig,
    DerivativeSource,
    Gains,
    Law,
    RotorParameters,
    gl_dc_gain,
    gl_weights,
    zoh_coefficients,
)
from fracpd_ros.tuning.errors import TuningError

if TYPE_CHECKING:
    from collections.abc import Callable

    from fracpd_ros.aliases import ComplexArray, FloatArray


OMEGA_POINTS = 800
"""Frequencies in a default grid (log-spaced)."""
OMEGA_MIN_RAD_S = 0.1
NYQUIST_FRACTION = 0.999
"""The default grid stops just below π/Ts, where the ZOH plant's zero and the
Tustin pole of the velocity path meet."""
_BISECTIONS = 60


def _omega(omega_rad_s: npt.ArrayLike) -> FloatArray:
    omega = np.asarray(omega_rad_s, dtype=np.float64)
    if omega.ndim != 1 or omega.size == 0 or not np.all(np.isfinite(omega) & (omega > 0.0)):
        msg = "omega: must be a non-empty one-dimensional array of finite frequencies > 0 rad/s"
        raise TuningError(msg)
    return omega


def _inertia(inertia_kgm2: float) -> float:
    if not (math.isfinite(inertia_kgm2) and inertia_kgm2 > 0.0):
        msg = f"inertia={inertia_kgm2!r} kg·m²: must be finite and > 0"
        raise TuningError(msg)
    return float(inertia_kgm2)


def default_omega(sample_time_s: float) -> FloatArray:
    """Log-spaced frequencies from 0.1 rad/s to just below the Nyquist frequency π/Ts."""
    top = NYQUIST_FRACTION * math.pi / sample_time_s
    return np.logspace(math.log10(OMEGA_MIN_RAD_S), math.log10(top), OMEGA_POINTS)


def fractional_term(gains: Gains) -> tuple[float, float] | None:
    """(order α, gain) of the law's fractional term: (1/2, K_hd) or (μ, K_fd); None for PD."""
    if gains.law is Law.PD:
        return None
    return (gains.mu, gains.kfd) if gains.law is Law.PD_MU else (0.5, gains.khd)


def controller_response(gains: Gains, omega_rad_s: npt.ArrayLike) -> ComplexArray:
    """C(jω) = K_p + Σ K_i (jω)^{a_i} (Eqs. 9–10), principal branch; N·m/rad."""
    s = 1j * _omega(omega_rad_s)
    total = np.full(s.shape, gains.kp, dtype=np.complex128)
    for term in gains.derivative_terms():
        total += term.gain * np.exp(term.order * np.log(s))
    return total


def gl_response(
    order: float, memory: int, sample_time_s: float, omega_rad_s: npt.ArrayLike
) -> ComplexArray:
    """F(e^{jωTs}) = Σ_{j<n} w_j e^{−jωjTs}/Ts^α (Eq. 2 with n terms), in s^{−α}."""
    omega = _omega(omega_rad_s)
    weights = gl_weights(order, memory) / sample_time_s**order
    delay = np.exp(-1j * omega * sample_time_s)
    return np.asarray(np.polyval(weights[::-1], delay), dtype=np.complex128)


def plant_response(
    rotor: RotorParameters, friction_kf: float, omega_rad_s: npt.ArrayLike
) -> ComplexArray:
    """θ/M = 1/(J s² + (K_f − K_f,c) s) at s = jω, rad/(N·m) (Eq. 5 with friction)."""
    s = 1j * _omega(omega_rad_s)
    damping = rotor.viscous_friction - friction_kf
    return np.asarray(1.0 / (rotor.inertia_kgm2 * s**2 + damping * s), dtype=np.complex128)


def sampled_plant_response(
    rotor: RotorParameters, friction_kf: float, sample_time_s: float, omega_rad_s: npt.ArrayLike
) -> tuple[ComplexArray, ComplexArray]:
    """P_θ(z) and P_ω(z) from the held M to the samples θ_k, ω_k, at z = e^{jωTs}.

    The exact ZOH step of the core, x⁺ = [[1, a01], [0, a11]] x + [b0, b1] u, with
    u = M + K_f,c ω_k: P_ω = b1/(z − a11 − b1 K_f,c),
    P_θ = (b0 + (a01 + b0 K_f,c) P_ω)/(z − 1).
    """
    omega = _omega(omega_rad_s)
    c = zoh_coefficients(rotor, sample_time_s)
    z = np.exp(1j * omega * sample_time_s)
    velocity = c.b1 / (z - c.a11 - c.b1 * friction_kf)
    position = (c.b0 + (c.a01 + c.b0 * friction_kf) * velocity) / (z - 1.0)
    return position, velocity


def open_loop_response(
    config: ControllerConfig, rotor: RotorParameters, omega_rad_s: npt.ArrayLike
) -> ComplexArray:
    """Continuous open loop L(jω) = C(jω)·θ/M(jω) of ``config``'s gains on ``rotor``."""
    plant = plant_response(rotor, config.friction_kf, omega_rad_s)
    return controller_response(config.gains, omega_rad_s) * plant


def implemented_open_loop_response(
    config: ControllerConfig, rotor: RotorParameters, omega_rad_s: npt.ArrayLike
) -> ComplexArray:
    """L(e^{jωTs}) = (K_p + K_frac F) P_θ + K_d·(P_ω or (1 − z^{−1})/Ts·P_θ) of the sampled loop."""
    omega = _omega(omega_rad_s)
    ts = config.sample_time_s
    gains = config.gains
    position, velocity = sampled_plant_response(rotor, config.friction_kf, ts, omega)
    stiffness = np.full(omega.shape, gains.kp, dtype=np.complex128)
    term = fractional_term(gains)
    if term is not None:
        stiffness += term[1] * gl_response(term[0], config.memory, ts, omega)
    if config.derivative_source is DerivativeSource.VELOCITY:
        rate = gains.kd * velocity
    else:
        rate = gains.kd * (1.0 - np.exp(-1j * omega * ts)) / ts * position
    return stiffness * position + rate


def implemented_controller_response(
    config: ControllerConfig, rotor: RotorParameters, omega_rad_s: npt.ArrayLike
) -> ComplexArray:
    """C(e^{jωTs}) = L(e^{jωTs})/P_θ(e^{jωTs}): the controller as the sampled loop sees it."""
    omega = _omega(omega_rad_s)
    position, _ = sampled_plant_response(rotor, config.friction_kf, config.sample_time_s, omega)
    return implemented_open_loop_response(config, rotor, omega) / position


def added_stiffness(config: ControllerConfig) -> float:
    """K_frac·Σ w_j/Ts^α: the static stiffness the truncated GL filter adds, N·m/rad."""
    term = fractional_term(config.gains)
    if term is None:
        return 0.0
    return term[1] * gl_dc_gain(term[0], config.memory, config.sample_time_s)


def effective_stiffness(config: ControllerConfig) -> float:
    """K_p + :func:`added_stiffness`: the implemented law's static stiffness C(1), N·m/rad."""
    return config.gains.kp + added_stiffness(config)


def fair_pd(config: ControllerConfig, inertia_kgm2: float, zeta: float = 1.0) -> Gains:
    """PD with K_p = the effective stiffness of ``config`` and damping ratio ζ (Eq. 12).

    K_d = 2ζ (K_p,eff J)^{1/2}; with ζ = 1 it is tuned like the paper's PD_1.0.
    """
    if not (math.isfinite(zeta) and zeta >= 0.0):
        msg = f"zeta={zeta!r}: must be finite and >= 0"
        raise TuningError(msg)
    stiffness = effective_stiffness(config)
    return Gains.pd(stiffness, kd=2.0 * zeta * math.sqrt(stiffness * _inertia(inertia_kgm2)))


@dataclass(frozen=True)
class Margins:
    """Gain crossover and phase margin of an open loop.

    Attributes
    ----------
    crossover_rad_s : float
        Lowest ω with |L(jω)| = 1, rad/s (NaN if |L| does not cross 1 in range).
    phase_margin_deg : float
        180° + ∠L at the crossover (phase unwrapped from the lowest frequency), °.

    """

    crossover_rad_s: float
    phase_margin_deg: float


def margins(response: Callable[[FloatArray], ComplexArray], omega_rad_s: npt.ArrayLike) -> Margins:
    """:class:`Margins` of ``response`` (L(ω)), bracketed on the grid and refined by bisection."""
    omega = _omega(omega_rad_s)
    values = response(omega)
    above = np.abs(values) > 1.0
    crossing = np.flatnonzero(above[:-1] & ~above[1:])
    if crossing.size == 0:
        return Margins(float("nan"), float("nan"))
    k = int(crossing[0])
    low, high = math.log(omega[k]), math.log(omega[k + 1])
    for _ in range(_BISECTIONS):
        mid = 0.5 * (low + high)
        if abs(response(np.array([math.exp(mid)]))[0]) > 1.0:
            low = mid
        else:
            high = mid
    crossover = math.exp(0.5 * (low + high))
    # The low-frequency phase is near −180° (a double integrator): refer it there.
    phase = unwrapped_phase_deg(np.append(values[: k + 1], response(np.array([crossover]))), -180.0)
    return Margins(crossover, float(180.0 + phase[-1]))


def unwrapped_phase_deg(values: ComplexArray, reference_deg: float) -> FloatArray:
    """Phase of ``values`` in degrees, unwrapped, starting within 180° of ``reference_deg``."""
    phase = np.degrees(np.unwrap(np.angle(values)))
    return np.asarray(phase - 360.0 * np.round((phase[0] - reference_deg) / 360.0), np.float64)


@dataclass(frozen=True)
class LawResponse:
    """Frequency data of one law, continuous and as implemented.

    Attributes
    ----------
    config : ControllerConfig
        Gains, Ts, n and friction compensation of the implementation.
    rotor : RotorParameters
        The plant's J and K_f.
    omega_rad_s : numpy.ndarray
        Frequencies, rad/s, shape ``(N,)``.
    controller, controller_implemented : numpy.ndarray
        C(jω) and C(e^{jωTs}), N·m/rad.
    open_loop, open_loop_implemented : numpy.ndarray
        L(jω) and L(e^{jωTs}), dimensionless.
    margins, margins_implemented : Margins
        Of the two open loops.
    gl_dc_gain : float
        Σ w_j/Ts^α of the fractional filter, s^{−α} (0 for PD).
    added_stiffness : float
        K_frac·gl_dc_gain, N·m/rad.

    """

    config: ControllerConfig
    rotor: RotorParameters
    omega_rad_s: FloatArray
    controller: ComplexArray
    controller_implemented: ComplexArray
    open_loop: ComplexArray
    open_loop_implemented: ComplexArray
    margins: Margins
    margins_implemented: Margins
    gl_dc_gain: float
    added_stiffness: float

    @property
    def effective_stiffness(self) -> float:
        """K_p + added stiffness, N·m/rad."""
        return self.config.gains.kp + self.added_stiffness


def law_response(
    config: ControllerConfig, rotor: RotorParameters, omega_rad_s: npt.ArrayLike | None = None
) -> LawResponse:
    """:class:`LawResponse` of ``config`` on ``rotor`` (default grid :func:`default_omega`)."""
    omega = default_omega(config.sample_time_s) if omega_rad_s is None else _omega(omega_rad_s)
    term = fractional_term(config.gains)

    def continuous(w: FloatArray) -> ComplexArray:
        return open_loop_response(config, rotor, w)

    def implemented(w: FloatArray) -> ComplexArray:
        return implemented_open_loop_response(config, rotor, w)

    return LawResponse(
        config=config,
        rotor=rotor,
        omega_rad_s=omega,
        controller=controller_response(config.gains, omega),
        controller_implemented=implemented_controller_response(config, rotor, omega),
        open_loop=continuous(omega),
        open_loop_implemented=implemented(omega),
        margins=margins(continuous, omega),
        margins_implemented=margins(implemented, omega),
        gl_dc_gain=0.0
        if term is None
        else gl_dc_gain(term[0], config.memory, config.sample_time_s),
        added_stiffness=added_stiffness(config),
    )
