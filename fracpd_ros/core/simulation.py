"""Closed-loop simulation: continuous time (exact operators) and discrete time."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from fracpd_ros.core import checks
from fracpd_ros.core.controller import ControllerConfig, FractionalController
from fracpd_ros.core.errors import CoreError
from fracpd_ros.core.gains import Gains, Term, Tuning, natural_frequency
from fracpd_ros.core.laplace import FractionalLoop, LoopBatch, TermBatch
from fracpd_ros.core.plant import RotorParameters, RotorPlant, RotorState
from fracpd_ros.core.setpoints import Onset, SetPoint

if TYPE_CHECKING:
    from fracpd_ros.aliases import FloatArray


@dataclass(frozen=True)
class SimulationResult:
    """Time series of one closed-loop run, all of shape ``(N,)``.

    Attributes
    ----------
    time_s : numpy.ndarray
        Sample times in s.
    reference, reference_velocity : numpy.ndarray
        θ_r in rad and ω_r in rad/s.
    position, velocity : numpy.ndarray
        θ in rad and ω in rad/s.
    error : numpy.ndarray
        e_θ = θ_r − θ in rad.
    control : numpy.ndarray
        Control-law torque M in N·m (Eqs. 6–7), without friction compensation.
    command : numpy.ndarray
        Command M*_r = M + K_f ω in N·m, as sent to the drive (after saturation).
    motion_start_s, motion_end_s : float
        When the set-point starts and stops moving (0 and t_fin for the paper's
        trapezoid; equal for a step), s.

    """

    time_s: FloatArray
    reference: FloatArray
    reference_velocity: FloatArray
    position: FloatArray
    velocity: FloatArray
    error: FloatArray
    control: FloatArray
    command: FloatArray
    motion_start_s: float = field(default=0.0)
    motion_end_s: float = field(default=0.0)

    def __post_init__(self) -> None:
        """Check that every series is one-dimensional and of the same length."""
        n = None
        for name in (
            "time_s",
            "reference",
            "reference_velocity",
            "position",
            "velocity",
            "error",
            "control",
            "command",
        ):
            value = np.asarray(getattr(self, name), dtype=np.float64)
            if value.ndim != 1 or (n is not None and value.size != n):
                msg = f"{name}: shape {value.shape} does not match time_s ({n},)"
                raise CoreError(msg)
            n = value.size
            value.flags.writeable = False
            object.__setattr__(self, name, value)


def _dimensionless_terms(gains: Gains, omega_n: float) -> tuple[Term, ...]:
    """c_i = K_i ω_n^{a_i} / K_p: the dimensional law on the time scale 1/ω_n."""
    return tuple(
        Term(t.gain * omega_n**t.order / gains.kp, t.order) for t in gains.derivative_terms()
    )


def continuous_response(
    loop: FractionalLoop, onsets: tuple[Onset, ...], time_ad: npt.ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Error, error rate and torque/K_p of the dimensionless loop (Eqs. 14–19).

    Each onset a·τ^k/k!·1(τ−τ_i) of the set-point (Laplace a e^{−sτ_i}/s^{k+1})
    contributes E = a s^{1−k}/D(s), sE and G_c,ad(s)·E, shifted by τ_i.
    Impulses at the onset instants are left out.
    """
    t = np.asarray(time_ad, dtype=np.float64)
    if t.ndim != 1 or not np.all(np.isfinite(t)):
        msg = f"time_ad: must be a one-dimensional array of finite times, got shape {t.shape}"
        raise CoreError(msg)
    error = np.zeros_like(t)
    rate = np.zeros_like(t)
    torque = np.zeros_like(t)
    control = (Term(1.0, 0.0), *loop.controller_terms)
    for onset in onsets:
        if not math.isfinite(onset.time_s):
            continue  # an offset from the infinite past: settled, zero error
        power = 1.0 - onset.degree
        parts = loop.inverses(
            (
                (Term(1.0, power),),
                (Term(1.0, power + 1.0),),
                tuple(Term(c.gain, c.order + power) for c in control),
            ),
            t - onset.time_s,
        )
        error += onset.amplitude * parts[0]
        rate += onset.amplitude * parts[1]
        torque += onset.amplitude * parts[2]
    return error, rate, torque


def simulate_continuous(
    gains: Gains,
    setpoint: SetPoint,
    time_s: npt.ArrayLike,
    rotor: RotorParameters | None = None,
) -> SimulationResult:
    """Continuous-time simulation (CTS) with exact fractional operators.

    The rotor J θ̈ = M*_r − K_f θ̇ with the compensation M*_r = M + K_f θ̇ exactly
    cancelling the friction (the paper's CTS), so the loop is Eq. 5 with the
    law of Eq. 6 or 7, solved by Laplace inversion (:mod:`.laplace`).

    Parameters
    ----------
    gains : Gains
        Law and dimensional gains.
    setpoint : SetPoint
        Reference θ_r(t).
    time_s : array_like
        Sample times in s, shape ``(N,)``.
    rotor : RotorParameters, optional
        J and K_f (paper values by default).

    """
    rotor = rotor or RotorParameters()
    t = np.asarray(time_s, dtype=np.float64)
    if t.ndim != 1 or not np.all(np.isfinite(t)):
        msg = f"time_s: must be a one-dimensional array of finite times, got shape {t.shape}"
        raise CoreError(msg)
    omega_n = natural_frequency(gains.kp, rotor.inertia_kgm2)
    loop = FractionalLoop(_dimensionless_terms(gains, omega_n))
    scaled = tuple(
        Onset(o.time_s * omega_n, o.amplitude / omega_n**o.degree, o.degree)
        for o in setpoint.onsets()
    )
    error, rate_ad, torque_ad = continuous_response(loop, scaled, t * omega_n)
    ref = setpoint.sample(t)
    velocity = ref.velocity - rate_ad * omega_n
    control = gains.kp * torque_ad
    command = control + rotor.viscous_friction * velocity
    return SimulationResult(
        t,
        ref.position,
        ref.velocity,
        ref.position - error,
        velocity,
        error,
        control,
        command,
        *_motion_times(setpoint),
    )


def _motion_times(setpoint: SetPoint) -> tuple[float, float]:
    """First and last onset: when the set-point starts and stops changing."""
    times = [o.time_s for o in setpoint.onsets() if math.isfinite(o.time_s)]
    return min(times, default=0.0), max(times, default=0.0)


def step_response(tuning: Tuning, time_ad: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Dimensionless unit-step response θ_ad(t_ad) and torque M_ad(t_ad) (Eqs. 14–15).

    The Dirac impulse of the D term at t_ad = 0 is left out of M_ad.
    """
    loop = FractionalLoop(tuning.derivative_terms())
    error, _, torque = continuous_response(loop, (Onset(0.0, 1.0, 0),), time_ad)
    return 1.0 - error, torque


def step_responses(loop: LoopBatch, time_ad: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """:func:`step_response` of every loop of a batch: θ_ad and M_ad, each ``(B, N)``.

    E = s/D(s) and M_ad = G_c,ad(s)·E (Eqs. 14–19) for a unit step; the Dirac
    impulse of a D term at t_ad = 0 is left out of M_ad.
    """
    one = np.ones((loop.size, 1))
    control = TermBatch((0.0, *loop.controller.orders), np.hstack((one, loop.controller.gains)))
    error, torque = loop.inverses((TermBatch((1.0,), one), control.shifted(1.0)), time_ad)
    return 1.0 - error, torque


def simulate_discrete(
    config: ControllerConfig,
    setpoint: SetPoint,
    duration_s: float,
    rotor: RotorParameters | None = None,
    *,
    delay_samples: int = 0,
) -> SimulationResult:
    """Discrete-time simulation (DTS): the sampled controller on the ZOH rotor.

    At t_k = k·Ts the controller reads θ_k, ω_k (exact samples: an ideal
    encoder) and the set-point, and returns M*_r,k; the rotor holds it for one
    period (exact ZOH, :class:`.RotorPlant`). With ``delay_samples`` = 1 the
    command computed at t_k is applied from t_{k+1} (a one-sample computation
    delay, zero torque before the first one arrives).

    Parameters
    ----------
    config : ControllerConfig
        The discrete controller (Ts, n, friction compensation, limit).
    setpoint : SetPoint
        Reference θ_r(t).
    duration_s : float
        Simulated time in s; samples k = 0 … round(duration/Ts).
    rotor : RotorParameters, optional
        J and K_f of the simulated rotor (paper values by default).
    delay_samples : int
        0 or more samples between computing and applying a command.

    """
    rotor = rotor or RotorParameters()
    ts = config.sample_time_s
    steps = round(checks.positive("duration_s", duration_s) / ts)
    if delay_samples < 0:
        msg = f"delay_samples={delay_samples!r}: must be an integer >= 0"
        raise CoreError(msg)
    t = np.arange(steps + 1, dtype=np.float64) * ts
    ref = setpoint.sample(t)
    controller = FractionalController(config)
    # The rotor rests where the set-point was before its first onset.
    rest = setpoint.sample(np.array([_motion_times(setpoint)[0] - 1.0]))
    plant = RotorPlant(rotor, ts, RotorState(float(rest.position[0]), 0.0))
    position = np.empty_like(t)
    velocity = np.empty_like(t)
    control = np.empty_like(t)
    command = np.empty_like(t)
    pending = [0.0] * delay_samples
    state = plant.state
    for k in range(t.size):
        position[k], velocity[k] = state
        out = controller.update(float(ref.position[k]), float(ref.velocity[k]), *state)
        command[k] = out.effort
        control[k] = out.unsaturated - out.friction
        pending.append(out.effort)
        state = plant.step(pending.pop(0))
    return SimulationResult(
        t,
        ref.position,
        ref.velocity,
        position,
        velocity,
        ref.position - position,
        control,
        command,
        *_motion_times(setpoint),
    )
