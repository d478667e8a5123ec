"""The nodes' parameters as plain data, and their validation as a whole.

Each node declares the :class:`ParameterSpec` list of its role (name, default,
description with units, range, read-only) and turns the complete set of values
into a validated settings object here, so the node layer only moves values
between ROS and these functions, and a parameter set is judged the same way at
start-up and when changed at run time: whole, with a :class:`CoreError` that
names the parameter, the value and what is allowed.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING, TypeVar

import yaml

from fracpd_ros.core import checks
from fracpd_ros.core.controller import ControllerConfig, DerivativeSource
from fracpd_ros.core.errors import CoreError
from fracpd_ros.core.gains import Gains, Tuning
from fracpd_ros.core.laws import Law
from fracpd_ros.core.paper_setup import (
    PAPER_FRICTION_KF,
    PAPER_INERTIA_KGM2,
    PAPER_MEMORY,
    PAPER_SAMPLE_TIME_S,
    PAPER_TORQUE_LIMIT_NM,
    PAPER_TRAJECTORY,
    TABLE3_GAINS,
    TRAJECTORY_TUNINGS,
)
from fracpd_ros.core.plant import RotorParameters
from fracpd_ros.core.setpoints import StepSetPoint, TrapezoidalProfile
from fracpd_ros.loop.rotor_sim import RotorSimConfig

if TYPE_CHECKING:
    from collections.abc import Mapping
    from pathlib import Path

    from fracpd_ros.aliases import ParameterValue

E = TypeVar("E", bound=StrEnum)

# The controller's defaults: Table 3's PDD^{1/2} set (K_fd, μ: its PD^μ set), and the
# dimensionless sets of Section 6 behind them (ζ, ψ of e″; φ of a′).
_PDD = TABLE3_GAINS[Law.PDD_HALF]
_PD_MU = TABLE3_GAINS[Law.PD_MU]
_E2 = TRAJECTORY_TUNINGS[Law.PDD_HALF]
_A1 = TRAJECTORY_TUNINGS[Law.PD_MU]

DEFAULT_JOINTS = ("rotor",)


class Mode(StrEnum):
    """Timing of the loop."""

    REALTIME = "realtime"
    """Wall-clock timers: the controller ticks every Ts on the latest state."""
    LOCKSTEP = "lockstep"
    """Sim time: the controller answers each state sample, the simulator waits for it."""


class CommandType(StrEnum):
    """Message type of the effort command."""

    FLOAT64_MULTI_ARRAY = "float64_multi_array"
    """std_msgs/Float64MultiArray on /effort_controller/commands (JointGroupEffortController)."""
    JOINT_STATE = "joint_state"
    """sensor_msgs/JointState (name + effort, stamped) on /joint_commands."""


class GainForm(StrEnum):
    """How the law's gains are given."""

    DIMENSIONAL = "dimensional"
    """kp, kd, khd, kfd, mu."""
    DIMENSIONLESS = "dimensionless"
    """zeta, psi, phi, mu with kp and inertia (Eqs. 11–13)."""


class Profile(StrEnum):
    """Set-point law of the trajectory node."""

    TRAPEZOID = "trapezoid"
    """The trapezoidal speed law of Section 6 (α, t_fin, θ_r)."""
    STEP = "step"
    """A position step of θ_r."""


@dataclass(frozen=True, slots=True)
class ParameterSpec:
    """One node parameter.

    Attributes
    ----------
    name : str
        Parameter name.
    default : bool, int, float, str or tuple of str
        Default value; its type is the parameter's type.
    description : str
        What it is, with its unit.
    low, high : float or None
        Inclusive range, if it has one (the node declares it in the descriptor).
    read_only : bool
        Fixed after start-up.

    """

    name: str
    default: ParameterValue
    description: str
    low: float | None = None
    high: float | None = None
    read_only: bool = False


def _choices(kind: type[StrEnum]) -> str:
    return ", ".join(m.value for m in kind)


_JOINTS = ParameterSpec(
    "joints", DEFAULT_JOINTS, "Joint names handled, one or more (array order).", read_only=True
)
_MODE = ParameterSpec("mode", Mode.REALTIME.value, f"Timing: {_choices(Mode)}.", read_only=True)
_SAMPLE_TIME = ParameterSpec(
    "sample_time",
    PAPER_SAMPLE_TIME_S,
    "Sampling time Ts of the controller (and of the lockstep simulator), s.",
    1e-4,
    1.0,
    read_only=True,
)

CONTROLLER_PARAMETERS: tuple[ParameterSpec, ...] = (
    _JOINTS,
    _MODE,
    ParameterSpec(
        "command_type",
        CommandType.FLOAT64_MULTI_ARRAY.value,
        f"Effort command message: {_choices(CommandType)}.",
        read_only=True,
    ),
    ParameterSpec("law", Law.PDD_HALF.value, f"Control law: {_choices(Law)}."),
    ParameterSpec(
        "gain_form", GainForm.DIMENSIONAL.value, f"How gains are given: {_choices(GainForm)}."
    ),
    ParameterSpec("kp", _PDD.kp, "Proportional gain K_p, N·m/rad (> 0; every law).", 0.0, 1e6),
    ParameterSpec("kd", _PDD.kd, "K_d, N·m·s/rad (pd, pdd_half; dimensional).", 0.0, 1e6),
    ParameterSpec("khd", _PDD.khd, "K_hd, N·m·s^½/rad (pdd_half; dimensional).", 0.0, 1e6),
    ParameterSpec("kfd", _PD_MU.kfd, "K_fd, N·m·s^μ/rad (pd_mu; dimensional).", 0.0, 1e6),
    ParameterSpec("mu", _PD_MU.mu, "Fractional order μ (pd_mu).", 0.0, 2.0),
    ParameterSpec("zeta", _E2.zeta, "ζ (Eq. 12; pd, pdd_half; dimensionless form).", 0.0, 1e3),
    ParameterSpec("psi", _E2.psi, "ψ (Eq. 13; pdd_half; dimensionless form).", 0.0, 1e3),
    ParameterSpec("phi", _A1.phi, "φ (Eq. 11; pd_mu; dimensionless form).", 0.0, 1e3),
    ParameterSpec(
        "inertia",
        PAPER_INERTIA_KGM2,
        "J for the dimensionless form, kg·m² (> 0).",
        0.0,
        1e3,
    ),
    _SAMPLE_TIME,
    ParameterSpec("memory", PAPER_MEMORY, "GL short-memory length n (weights).", 1, 10000),
    ParameterSpec(
        "friction_compensation",
        PAPER_FRICTION_KF,
        "Viscous friction compensation K_f in M*_r = M + K_f ω, N·m·s/rad.",
        0.0,
        1e3,
    ),
    ParameterSpec("effort_limit", PAPER_TORQUE_LIMIT_NM, "Limit on |M*_r|, N·m (> 0).", 0.0, 1e6),
    ParameterSpec(
        "derivative_source",
        DerivativeSource.VELOCITY.value,
        f"Integer derivative from: {_choices(DerivativeSource)}.",
    ),
    ParameterSpec(
        "state_timeout",
        0.1,
        "Watchdog: zero effort when a joint has no state for this long, s (> 0).",
        0.0,
        60.0,
    ),
    ParameterSpec(
        "retune_transfer_samples",
        20,
        "Samples over which a retune's torque offset fades out (0: switch at once).",
        0,
        100000,
    ),
)

SIMULATOR_PARAMETERS: tuple[ParameterSpec, ...] = (
    _JOINTS,
    _MODE,
    ParameterSpec("inertia", PAPER_INERTIA_KGM2, "Rotor inertia J, kg·m² (> 0).", 0.0, 1e3),
    ParameterSpec(
        "viscous_friction", PAPER_FRICTION_KF, "Viscous friction K_f, N·m·s/rad.", 0.0, 1e3
    ),
    ParameterSpec("coulomb_friction", 0.0, "Coulomb friction F_c, N·m.", 0.0, 1e3),
    ParameterSpec(
        "torque_limit", PAPER_TORQUE_LIMIT_NM, "Drive torque limit, N·m (> 0).", 0.0, 1e6
    ),
    ParameterSpec("encoder_resolution", 0.0, "Encoder angle quantum, rad (0: ideal).", 0.0, 1.0),
    ParameterSpec("velocity_noise", 0.0, "Speed noise standard deviation, rad/s.", 0.0, 1e3),
    ParameterSpec("noise_seed", 0, "Seed of the speed noise.", 0, 2**31 - 1, read_only=True),
    ParameterSpec("initial_position", 0.0, "Angle at start-up, rad.", -1e9, 1e9, read_only=True),
    ParameterSpec(
        "state_rate", 1000.0, "Real time: joint-state rate, Hz.", 1.0, 20000.0, read_only=True
    ),
    _SAMPLE_TIME,
    ParameterSpec(
        "command_timeout",
        0.05,
        "Real time: zero torque when the last command is older than this, s (> 0).",
        0.0,
        60.0,
    ),
    ParameterSpec(
        "clock_period",
        0.0,
        "Lockstep: sim time between /clock messages, s (0: every sample).",
        0.0,
        60.0,
        read_only=True,
    ),
    ParameterSpec(
        "resend_timeout",
        0.02,
        "Lockstep: re-publish the state when no command came within this wall time, s (> 0).",
        0.0,
        60.0,
        read_only=True,
    ),
)

TRAJECTORY_PARAMETERS: tuple[ParameterSpec, ...] = (
    _JOINTS,
    ParameterSpec(
        "profile", Profile.TRAPEZOID.value, f"Set-point law: {_choices(Profile)}.", read_only=True
    ),
    ParameterSpec(
        "alpha",
        PAPER_TRAJECTORY.alpha,
        "Trapezoid: fraction of t_fin spent accelerating, in (0, 0.5).",
        0.0,
        0.5,
        read_only=True,
    ),
    ParameterSpec(
        "t_fin",
        PAPER_TRAJECTORY.duration_s,
        "Trapezoid: duration t_fin, s (> 0).",
        0.0,
        1e6,
        read_only=True,
    ),
    ParameterSpec(
        "theta_r",
        PAPER_TRAJECTORY.displacement_rad,
        "Total rotation θ_r (trapezoid) or step height, rad.",
        -1e9,
        1e9,
        read_only=True,
    ),
    ParameterSpec(
        "start_position", 0.0, "Angle the motion starts from, rad.", -1e9, 1e9, read_only=True
    ),
    ParameterSpec(
        "start_delay",
        0.0,
        "Start this long after publishing, s; 0: stamp 0, start at the controller's next sample.",
        0.0,
        1e6,
        read_only=True,
    ),
    ParameterSpec(
        "exit_after_send",
        False,
        "Exit (status 0) once the trajectory is acknowledged, instead of idling.",
        read_only=True,
    ),
    ParameterSpec(
        "min_subscribers",
        1,
        "Publish once this many subscriptions are matched (the controller, plus a recorder).",
        1,
        1000,
        read_only=True,
    ),
)


def _value(values: Mapping[str, ParameterValue], name: str) -> ParameterValue:
    try:
        return values[name]
    except KeyError as exc:
        msg = f"{name}: parameter missing"
        raise CoreError(msg) from exc


def _float(values: Mapping[str, ParameterValue], name: str) -> float:
    value = _value(values, name)
    if isinstance(value, bool) or not isinstance(value, int | float):
        msg = f"{name}={value!r}: must be a number"
        raise CoreError(msg)
    return checks.finite(name, value)


def _int(values: Mapping[str, ParameterValue], name: str) -> int:
    value = _value(values, name)
    if isinstance(value, bool) or not isinstance(value, int):
        msg = f"{name}={value!r}: must be an integer"
        raise CoreError(msg)
    return value


def _choice(values: Mapping[str, ParameterValue], name: str, kind: type[E]) -> E:
    value = _value(values, name)
    try:
        return kind(str(value))
    except ValueError as exc:
        msg = f"{name}={value!r}: must be one of {', '.join(m.value for m in kind)}"
        raise CoreError(msg) from exc


def _joints(values: Mapping[str, ParameterValue]) -> tuple[str, ...]:
    joints = _value(values, "joints")
    if (
        not isinstance(joints, tuple | list)
        or not joints
        or not all(joints)
        or len(set(joints)) != len(joints)
    ):
        msg = f"joints={joints!r}: must be one or more distinct, non-empty names"
        raise CoreError(msg)
    return tuple(joints)


def _positive(values: Mapping[str, ParameterValue], name: str) -> float:
    return checks.positive(name, _float(values, name))


def _non_negative(values: Mapping[str, ParameterValue], name: str) -> float:
    return checks.non_negative(name, _float(values, name))


@dataclass(frozen=True, slots=True)
class ControllerSettings:
    """Everything ``controller_node``'s parameters define, validated."""

    joints: tuple[str, ...]
    mode: Mode
    command_type: CommandType
    config: ControllerConfig
    state_timeout_s: float
    transfer_samples: int


def controller_gains(values: Mapping[str, ParameterValue]) -> Gains:
    """The law's gains from the parameters; gains of other laws are ignored.

    Raises
    ------
    CoreError
        Naming the offending parameter.

    """
    law = _choice(values, "law", Law)
    kp = _float(values, "kp")
    if _choice(values, "gain_form", GainForm) is GainForm.DIMENSIONLESS:
        inertia = _positive(values, "inertia")
        own = {name: _float(values, name) for name in law.info.dimensionless}
        return Tuning(law, **own).gains(kp, inertia)
    return Gains(law, kp, **{name: _float(values, name) for name in law.info.gains})


def controller_settings(values: Mapping[str, ParameterValue]) -> ControllerSettings:
    """Validate a complete set of controller parameters (names as :data:`CONTROLLER_PARAMETERS`).

    Raises
    ------
    CoreError
        The first invalid value, named with what is allowed; nothing is half-applied
        because nothing is applied here.

    """
    config = ControllerConfig(
        controller_gains(values),
        sample_time_s=_positive(values, "sample_time"),
        memory=checks.count("memory", _int(values, "memory")),
        friction_kf=_non_negative(values, "friction_compensation"),
        effort_limit=_positive(values, "effort_limit"),
        derivative_source=_choice(values, "derivative_source", DerivativeSource),
    )
    return ControllerSettings(
        joints=_joints(values),
        mode=_choice(values, "mode", Mode),
        command_type=_choice(values, "command_type", CommandType),
        config=config,
        state_timeout_s=_positive(values, "state_timeout"),
        transfer_samples=checks.count(
            "retune_transfer_samples", _int(values, "retune_transfer_samples"), low=0
        ),
    )


@dataclass(frozen=True, slots=True)
class SimulatorSettings:
    """Everything ``rotor_sim_node``'s parameters define, validated."""

    joints: tuple[str, ...]
    mode: Mode
    model: RotorSimConfig
    initial_position_rad: float
    state_period_s: float
    sample_time_s: float
    command_timeout_s: float
    resend_timeout_s: float
    clock_period_s: float


def simulator_settings(values: Mapping[str, ParameterValue]) -> SimulatorSettings:
    """Validate a complete set of simulator parameters (names as :data:`SIMULATOR_PARAMETERS`)."""
    rotor = RotorParameters(_positive(values, "inertia"), _non_negative(values, "viscous_friction"))
    model = RotorSimConfig(
        rotor,
        coulomb_friction_nm=_non_negative(values, "coulomb_friction"),
        torque_limit_nm=_positive(values, "torque_limit"),
        encoder_resolution_rad=_non_negative(values, "encoder_resolution"),
        velocity_noise_rad_s=_non_negative(values, "velocity_noise"),
        noise_seed=checks.count("noise_seed", _int(values, "noise_seed"), low=0),
    )
    return SimulatorSettings(
        joints=_joints(values),
        mode=_choice(values, "mode", Mode),
        model=model,
        initial_position_rad=_float(values, "initial_position"),
        state_period_s=1.0 / _positive(values, "state_rate"),
        sample_time_s=_positive(values, "sample_time"),
        command_timeout_s=_positive(values, "command_timeout"),
        resend_timeout_s=_positive(values, "resend_timeout"),
        clock_period_s=_non_negative(values, "clock_period"),
    )


@dataclass(frozen=True, slots=True)
class TrajectorySettings:
    """Everything ``trajectory_node``'s parameters define, validated."""

    joints: tuple[str, ...]
    setpoint: TrapezoidalProfile | StepSetPoint
    start_delay_s: float
    exit_after_send: bool
    min_subscribers: int = 1


def trajectory_settings(values: Mapping[str, ParameterValue]) -> TrajectorySettings:
    """Validate a complete set of trajectory parameters (names as :data:`TRAJECTORY_PARAMETERS`)."""
    start = _float(values, "start_position")
    theta_r = _float(values, "theta_r")
    setpoint: TrapezoidalProfile | StepSetPoint
    if _choice(values, "profile", Profile) is Profile.TRAPEZOID:
        # TrapezoidalProfile names alpha itself; t_fin is checked under its own name.
        t_fin = _positive(values, "t_fin")
        setpoint = TrapezoidalProfile(_float(values, "alpha"), t_fin, theta_r, 0.0, start)
    else:
        setpoint = StepSetPoint(theta_r, 0.0, start)
    return TrajectorySettings(
        _joints(values),
        setpoint,
        _non_negative(values, "start_delay"),
        exit_after_send=_value(values, "exit_after_send") is True,
        min_subscribers=checks.count("min_subscribers", _int(values, "min_subscribers")),
    )


def check_range(specs: tuple[ParameterSpec, ...], name: str, value: float) -> float:
    """``value`` if it is within the range parameter ``name`` declares (rclpy enforces it).

    Raises
    ------
    CoreError
        ``name`` is not among ``specs``, or ``value`` is outside its range.

    """
    spec = next((s for s in specs if s.name == name), None)
    if spec is None:
        msg = f"{name}: no such parameter"
        raise CoreError(msg)
    if spec.low is None or spec.high is None:
        return checks.finite(name, value)
    return checks.in_range(name, value, spec.low, spec.high)


def defaults(specs: tuple[ParameterSpec, ...]) -> dict[str, ParameterValue]:
    """``{name: default}`` of ``specs``."""
    return {spec.name: spec.default for spec in specs}


def _plain(value: ParameterValue) -> bool | int | float | str | list[str]:
    return list(value) if isinstance(value, tuple) else value


def params_file_text(node: str, values: Mapping[str, ParameterValue]) -> str:
    """A ROS 2 params-file (``--ros-args --params-file``) that gives ``node`` these ``values``.

    YAML 1.1 as rcl's parser reads it (PyYAML's emitter): every float carries a
    ``.`` (``1.0e-05``), so it loads as a double; a string that would read as
    another type is quoted; string arrays are lists.
    """
    document = {node: {"ros__parameters": {name: _plain(v) for name, v in values.items()}}}
    return yaml.safe_dump(document, default_flow_style=False, sort_keys=False, allow_unicode=True)


def override_argument(name: str, value: ParameterValue) -> str:
    """``name:=value`` for ``--ros-args -p``, the value written as in :func:`params_file_text`."""
    text = yaml.safe_dump(_plain(value), default_flow_style=True, allow_unicode=True, width=2**31)
    return f"{name}:={text.removesuffix(chr(10)).removesuffix(chr(10) + '...')}"


def write_params_file(path: Path, node: str, values: Mapping[str, ParameterValue]) -> Path:
    """Write :func:`params_file_text` to ``path`` (UTF-8); the path."""
    path.write_text(params_file_text(node, values), encoding="utf-8")
    return path
