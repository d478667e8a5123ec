"""Discrete-time PD, PD^μ and PDD^{1/2} controllers, one ``update`` per sample."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import StrEnum
from typing import TYPE_CHECKING, NamedTuple

from fracpd_ros.core import checks
from fracpd_ros.core.errors import CoreError
from fracpd_ros.core.grunwald import GLFilter
from fracpd_ros.core.laws import Law
from fracpd_ros.core.paper_setup import PAPER_MEMORY, PAPER_SAMPLE_TIME_S

if TYPE_CHECKING:
    from fracpd_ros.core.gains import Gains


class DerivativeSource(StrEnum):
    """Where the integer derivative ė comes from."""

    VELOCITY = "velocity"
    """ė = ω_r − ω from the measured velocity (the paper's encoder velocity)."""
    DIFFERENCE = "difference"
    """ė = (e_k − e_{k−1})/Ts, the first-order GL difference of the error."""


class ControlOutput(NamedTuple):
    """What one controller update computed; torques in N·m, error in rad."""

    effort: float
    """Command M*_r after saturation: what is sent to the drive."""
    unsaturated: float
    """M + K_f ω before saturation."""
    error: float
    """e = θ_r − θ."""
    proportional: float
    """K_p e."""
    derivative: float
    """K_d ė (0 for ``pd_mu``)."""
    fractional: float
    """K_hd D^{1/2} e or K_fd D^μ e (0 for ``pd``)."""
    friction: float
    """Friction compensation K_f ω."""
    saturated: bool
    """Whether ``effort`` was clamped to the limit."""
    transfer: float = 0.0
    """Bumpless-transfer offset in ``unsaturated`` (0 except just after a retune)."""


@dataclass(frozen=True, slots=True)
class ControllerConfig:
    """Everything that defines a discrete controller, validated.

    Parameters
    ----------
    gains : Gains
        The law and its dimensional gains.
    sample_time_s : float
        Sampling time Ts in s, > 0 (paper: 0.006).
    memory : int
        GL short-memory length n: weights w_0 … w_{n-1}, n >= 1 (paper: 6).
    friction_kf : float
        Viscous friction compensation K_f in N·m·s/rad, >= 0; M*_r = M + K_f ω.
    effort_limit : float
        Symmetric limit on |M*_r| in N·m, > 0 (``inf`` for none).
    derivative_source : DerivativeSource
        Measured velocity or a difference of the error.

    """

    gains: Gains
    sample_time_s: float = PAPER_SAMPLE_TIME_S
    memory: int = PAPER_MEMORY
    friction_kf: float = 0.0
    effort_limit: float = math.inf
    derivative_source: DerivativeSource = DerivativeSource.VELOCITY

    def __post_init__(self) -> None:
        """Check every field."""
        checks.positive("sample_time_s", self.sample_time_s)
        checks.count("memory", self.memory)
        checks.non_negative("friction_kf", self.friction_kf)
        if not (self.effort_limit > 0.0):
            msg = f"effort_limit={self.effort_limit!r}: must be in (0, inf]"
            raise CoreError(msg)
        try:
            object.__setattr__(self, "derivative_source", DerivativeSource(self.derivative_source))
        except ValueError as exc:
            choices = ", ".join(m.value for m in DerivativeSource)
            msg = f"derivative_source={self.derivative_source!r}: must be one of {choices}"
            raise CoreError(msg) from exc

    def with_gains(self, gains: Gains) -> ControllerConfig:
        """The same configuration with other gains."""
        return replace(self, gains=gains)


class FractionalController:
    """PD / PD^μ / PDD^{1/2} law with GL short-memory filters (Eqs. 2, 6, 7).

    The state (the filter memories of the error) is separate from the output
    clamp: saturation limits what is returned, never what is remembered.

    Parameters
    ----------
    config : ControllerConfig
        Law, gains, sampling, friction compensation and limit.

    """

    __slots__ = (
        "_config",
        "_difference",
        "_fractional",
        "_fractional_gain",
        "_kd",
        "_kf",
        "_kp",
        "_limit",
        "_transfer_from",
        "_transfer_left",
        "_transfer_offset",
        "_transfer_samples",
    )

    def __init__(self, config: ControllerConfig) -> None:
        self._difference: GLFilter | None = None
        self._fractional: GLFilter | None = None
        self._transfer_from: FractionalController | None = None
        self._transfer_offset = 0.0
        self._transfer_left = 0
        self._transfer_samples = 0
        self._configure(config)

    @property
    def config(self) -> ControllerConfig:
        """The configuration in force."""
        return self._config

    def _configure(self, config: ControllerConfig) -> None:
        gains = config.gains
        ts = config.sample_time_s
        self._config = config
        self._kp = gains.kp
        self._kd = gains.kd
        self._kf = config.friction_kf
        self._limit = config.effort_limit
        old_history = None if self._fractional is None else self._fractional.history()
        if gains.law is Law.PD:
            self._fractional, self._fractional_gain = None, 0.0
        else:
            order, gain = (gains.mu, gains.kfd) if gains.law is Law.PD_MU else (0.5, gains.khd)
            self._fractional = GLFilter(order, config.memory, ts)
            self._fractional_gain = gain
        old_difference = None if self._difference is None else self._difference.history()
        # A first-order difference is the GL filter of order 1 with two weights.
        use_velocity = config.derivative_source is DerivativeSource.VELOCITY
        self._difference = None if use_velocity else GLFilter(1.0, 2, ts)
        # The filters hold past errors, not past torques: keeping them keeps the
        # memory of the error across a retune (and across a change of n).
        if self._fractional is not None and old_history is not None:
            self._fractional.reset(old_history)
        if self._difference is not None and old_difference is not None:
            self._difference.reset(old_difference)

    def reconfigure(self, config: ControllerConfig, *, transfer_samples: int = 0) -> None:
        """Switch to ``config`` keeping the memory of past errors.

        The filters hold past errors, which do not depend on the law: a filter
        that both laws have (D^{1/2} or D^μ, the difference) keeps its samples,
        up to the new memory length n; a filter the old law lacked starts at rest.

        Parameters
        ----------
        config : ControllerConfig
            The new law, gains, sampling, compensation and limit.
        transfer_samples : int
            N >= 0. With N >= 1 the switch is bumpless: at the next update the
            previous law is evaluated on the same sample too, and the offset
            Δ = (previous − new) unsaturated command is added to the new law's
            output as Δ·(N − j)/N at the j-th update after the switch, j = 0 … N−1,
            so the first command equals the previous law's and the difference
            fades out linearly over N samples (N·Ts seconds). With N = 0 (default)
            the new law applies at once and any fade in progress is dropped.

        """
        checks.count("transfer_samples", transfer_samples, low=0)
        previous = self._copy() if transfer_samples else None
        self._configure(config)
        self._transfer_from = previous
        self._transfer_samples = transfer_samples
        self._transfer_left = 0
        self._transfer_offset = 0.0

    def _copy(self) -> FractionalController:
        """An independent controller in the same state (filters, fade in progress)."""
        clone = FractionalController(self._config)
        for mine, theirs in (
            (self._fractional, clone._fractional),
            (self._difference, clone._difference),
        ):
            if mine is not None and theirs is not None:
                theirs.reset(mine.history())
        clone._transfer_from = self._transfer_from
        clone._transfer_offset = self._transfer_offset
        clone._transfer_left = self._transfer_left
        clone._transfer_samples = self._transfer_samples
        return clone

    def reset(self) -> None:
        """Forget all past errors (filters at rest) and any bumpless transfer in progress."""
        for gl_filter in (self._fractional, self._difference):
            if gl_filter is not None:
                gl_filter.reset()
        self._transfer_from = None
        self._transfer_left = 0
        self._transfer_offset = 0.0

    def update(
        self, position_ref: float, velocity_ref: float, position: float, velocity: float
    ) -> ControlOutput:
        """Advance one sample and return the command.

        Parameters
        ----------
        position_ref, velocity_ref : float
            Set-point θ_r in rad and ω_r in rad/s.
        position, velocity : float
            Measured θ in rad and ω in rad/s.

        Raises
        ------
        CoreError
            If any input is not finite; the state is then left unchanged.

        """
        isfinite = math.isfinite
        if not (
            isfinite(position_ref)
            and isfinite(velocity_ref)
            and isfinite(position)
            and isfinite(velocity)
        ):
            msg = (
                "update: inputs must be finite, got "
                f"position_ref={position_ref!r}, velocity_ref={velocity_ref!r}, "
                f"position={position!r}, velocity={velocity!r}"
            )
            raise CoreError(msg)
        error = position_ref - position
        velocity_error = velocity_ref - velocity
        if not (isfinite(error) and isfinite(velocity_error)):
            msg = f"update: error {error!r} or rate {velocity_error!r} overflowed"
            raise CoreError(msg)
        difference = self._difference
        error_rate = velocity_error if difference is None else difference.update(error)
        fractional = (
            0.0
            if self._fractional is None
            else self._fractional_gain * self._fractional.update(error)
        )
        proportional = self._kp * error
        derivative = self._kd * error_rate
        friction = self._kf * velocity
        law = proportional + derivative + fractional + friction
        transfer = 0.0
        if self._transfer_from is not None:
            previous = self._transfer_from.update(position_ref, velocity_ref, position, velocity)
            self._transfer_from = None
            self._transfer_offset = previous.unsaturated - law
            self._transfer_left = self._transfer_samples
        if self._transfer_left:
            transfer = self._transfer_offset * self._transfer_left / self._transfer_samples
            self._transfer_left -= 1
        unsaturated = law + transfer
        if not isfinite(unsaturated):
            msg = f"update: command {unsaturated!r} is not finite (error {error!r})"
            raise CoreError(msg)
        limit = self._limit
        effort = min(max(unsaturated, -limit), limit)
        return ControlOutput(
            effort,
            unsaturated,
            error,
            proportional,
            derivative,
            fractional,
            friction,
            effort != unsaturated,
            transfer,
        )
