"""The simulated drive and rotor behind ``rotor_sim_node``: torque limit, friction, sensors.

The rotor is :class:`~fracpd_ros.core.plant.RotorPlant` (J θ̈ = M − K_f θ̇, exact
zero-order hold), advanced over any interval; on top of it:

- the drive clamps the commanded torque to ±``torque_limit_nm``;
- optional Coulomb friction F_c: J θ̈ = M − K_f θ̇ − F_c sgn θ̇, with stiction at
  rest (the rotor stays at rest while |M| <= F_c). Within an interval the sign
  of θ̇ is constant except where the rotor stops: the stop instant is solved in
  closed form, the rotor is put at rest there, and the rest of the interval
  starts from rest, so the integration stays exact;
- the encoder quantises the angle to ``encoder_resolution_rad`` (floor, as an
  incremental counter), and the speed estimate has Gaussian noise of standard
  deviation ``velocity_noise_rad_s`` from a seeded generator (reproducible).

With all options off the simulator takes the same steps as the DTS
(:func:`~fracpd_ros.core.simulation.simulate_discrete`), bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fracpd_ros.core import checks
from fracpd_ros.core.errors import CoreError
from fracpd_ros.core.paper_setup import PAPER_TORQUE_LIMIT_NM
from fracpd_ros.core.plant import RotorParameters, RotorPlant, RotorState


@dataclass(frozen=True, slots=True)
class RotorSimConfig:
    """Drive, rotor and sensor model, validated.

    Parameters
    ----------
    rotor : RotorParameters
        J in kg·m² and viscous friction K_f in N·m·s/rad.
    coulomb_friction_nm : float
        F_c in N·m, >= 0 (0: none).
    torque_limit_nm : float
        Drive limit on |M| in N·m, > 0 (paper motor: 3.4; ``inf`` for none).
    encoder_resolution_rad : float
        Angle quantum in rad, >= 0 (0: ideal encoder).
    velocity_noise_rad_s : float
        Standard deviation of the speed measurement noise in rad/s, >= 0.
    noise_seed : int
        Seed of the noise generator, >= 0.

    """

    rotor: RotorParameters = field(default_factory=RotorParameters)
    coulomb_friction_nm: float = 0.0
    torque_limit_nm: float = PAPER_TORQUE_LIMIT_NM
    encoder_resolution_rad: float = 0.0
    velocity_noise_rad_s: float = 0.0
    noise_seed: int = 0

    def __post_init__(self) -> None:
        """Check every field."""
        checks.non_negative("coulomb_friction_nm", self.coulomb_friction_nm)
        if not self.torque_limit_nm > 0.0:
            msg = f"torque_limit_nm={self.torque_limit_nm!r}: must be in (0, inf]"
            raise CoreError(msg)
        checks.non_negative("encoder_resolution_rad", self.encoder_resolution_rad)
        checks.non_negative("velocity_noise_rad_s", self.velocity_noise_rad_s)
        checks.count("noise_seed", self.noise_seed, low=0)


class RotorSimulator:
    """One simulated axis: hold a torque, advance time, read the sensors.

    Parameters
    ----------
    config : RotorSimConfig
        The model.
    state : RotorState
        Initial angle (rad) and speed (rad/s).

    """

    __slots__ = ("_config", "_rng", "_state", "_torque")

    def __init__(
        self,
        config: RotorSimConfig,
        state: RotorState = RotorState(0.0, 0.0),  # noqa: B008 - immutable NamedTuple
    ) -> None:
        self._config = config
        self._state = RotorState(
            checks.finite("position", state.position), checks.finite("velocity", state.velocity)
        )
        self._torque = 0.0
        self._rng = np.random.default_rng(config.noise_seed)

    @property
    def state(self) -> RotorState:
        """True angle (rad) and speed (rad/s)."""
        return self._state

    @property
    def torque_nm(self) -> float:
        """The torque the drive applies now (after its limit), N·m."""
        return self._torque

    def reconfigure(self, config: RotorSimConfig) -> None:
        """Use ``config`` from now on; the state and the command are kept (re-clamped)."""
        self._config = config
        self.apply(self._torque)

    def apply(self, torque_nm: float) -> float:
        """Command ``torque_nm``; return what the drive applies (clamped), N·m.

        Raises
        ------
        CoreError
            The command is not finite; the applied torque is unchanged.

        """
        command = checks.finite("torque_nm", torque_nm)
        limit = self._config.torque_limit_nm
        self._torque = min(max(command, -limit), limit)
        return self._torque

    def advance(self, duration_s: float) -> RotorState:
        """Hold the applied torque for ``duration_s`` (> 0) seconds; the new true state."""
        remaining = checks.positive("duration_s", duration_s)
        coulomb = self._config.coulomb_friction_nm
        state = self._state
        if coulomb == 0.0:
            self._state = RotorPlant(self._config.rotor, remaining, state).step(self._torque)
            return self._state
        # At most two pieces: moving until the rotor stops, then from rest.
        while True:
            if state.velocity == 0.0:
                if abs(self._torque) <= coulomb:
                    break  # stiction holds it
                drive = self._torque - math.copysign(coulomb, self._torque)
                state = RotorPlant(self._config.rotor, remaining, state).step(drive)
                break
            drive = self._torque - math.copysign(coulomb, state.velocity)
            stop_s = self._time_to_stop(state.velocity, drive)
            if stop_s >= remaining:
                state = RotorPlant(self._config.rotor, remaining, state).step(drive)
                break
            stopped = RotorPlant(self._config.rotor, stop_s, state).step(drive)
            state = RotorState(stopped.position, 0.0)
            remaining -= stop_s
        self._state = state
        return state

    def _time_to_stop(self, velocity: float, drive_nm: float) -> float:
        """When ω(t) = ω∞ + (ω₀ − ω∞) e^{−t K_f/J} (ω∞ = M/K_f) reaches 0; inf if never."""
        if velocity * drive_nm >= 0.0:
            return math.inf  # accelerating, or coasting on viscous friction alone
        rotor = self._config.rotor
        if rotor.viscous_friction == 0.0:
            return -velocity * rotor.inertia_kgm2 / drive_nm
        final = drive_nm / rotor.viscous_friction
        rate = rotor.viscous_friction / rotor.inertia_kgm2
        return -math.log(final / (final - velocity)) / rate

    def measure(self) -> RotorState:
        """What the sensors read: quantised angle (rad) and noisy speed (rad/s)."""
        position, velocity = self._state
        quantum = self._config.encoder_resolution_rad
        if quantum > 0.0:
            position = math.floor(position / quantum) * quantum
        sigma = self._config.velocity_noise_rad_s
        if sigma > 0.0:
            velocity += float(self._rng.normal(0.0, sigma))
        return RotorState(position, velocity)
