"""Joint trajectories as set-points, with ros2_control joint_trajectory_controller semantics.

A :class:`JointTrajectory` is the content of a ``trajectory_msgs/JointTrajectory``
message, validated: ``time_from_start`` strictly increasing, one position per
joint in every point, velocities and accelerations either in every point or in
none, and a last point at rest (the joint_trajectory_controller default
``allow_nonzero_velocity_at_trajectory_end: false``), so that holding it after
the end is consistent.

A :class:`TrajectoryFollower` turns trajectories into the set-point of each
joint over time, as the joint_trajectory_controller does:

- before any trajectory it holds the position measured at its first sample;
- a trajectory starts at its ``start_time_ns`` or, if that is 0 ("start now"),
  at the first sample after it was submitted; until then the set-point in force
  (the running trajectory, or the hold) goes on;
- it takes over at its first sample at or after the start (the hand-over).
  From the set-point in force there to the first point, and between consecutive
  points, position and velocity are interpolated with the derivatives the
  points carry: linear with positions only, cubic Hermite with velocities,
  quintic with accelerations too. A first point at ``time_from_start`` 0 is
  reached at once, so a single such point is a step set-point at the start;
- after the last point the set-point holds it;
- a new trajectory replaces the running one at its hand-over, from the running
  set-point (as the joint_trajectory_controller with ``open_loop_control``:
  continuous in the reference, whatever the error);
- a trajectory without points stops the motion: hold the set-point position.

Times are integer nanoseconds on the caller's clock (ROS time or sim time);
only differences from the trajectory start are converted to float seconds.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import numpy.typing as npt

from fracpd_ros.core.errors import CoreError
from fracpd_ros.core.setpoints import StepSetPoint, TrapezoidalProfile

if TYPE_CHECKING:
    from collections.abc import Sequence

    from fracpd_ros.aliases import FloatArray, IntArray


NS_PER_S = 1_000_000_000
_COEFFICIENTS = 6
"""Polynomial coefficients stored per segment: enough for the quintic."""


class Interpolation(StrEnum):
    """How positions are interpolated between two points (set by the fields the points carry)."""

    LINEAR = "linear"
    """Positions only: straight line, constant velocity (p₁ − p₀)/T."""
    CUBIC = "cubic"
    """Positions and velocities: cubic Hermite."""
    QUINTIC = "quintic"
    """Positions, velocities and accelerations: quintic."""


@dataclass(frozen=True)
class TrajectoryPoint:
    """One waypoint: positions (rad), optional velocities (rad/s) and accelerations (rad/s²).

    Parameters
    ----------
    time_from_start_s : float
        When the point is reached, s after the trajectory start, >= 0.
    positions : sequence of float
        One position per joint, rad.
    velocities, accelerations : sequence of float
        Empty, or one value per joint (rad/s, rad/s²).
    effort : sequence of float
        Must be empty: feed-forward effort is not supported (rejected, not ignored).

    """

    time_from_start_s: float
    positions: tuple[float, ...]
    velocities: tuple[float, ...] = ()
    accelerations: tuple[float, ...] = ()
    effort: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        """Store the fields as tuples of floats (validation needs the trajectory's context)."""
        for name in ("positions", "velocities", "accelerations", "effort"):
            object.__setattr__(self, name, tuple(float(v) for v in getattr(self, name)))
        object.__setattr__(self, "time_from_start_s", float(self.time_from_start_s))


def _check_point(
    index: int, point: TrajectoryPoint, joints: int, fields: tuple[bool, bool]
) -> None:
    where = f"points[{index}]"
    if not (math.isfinite(point.time_from_start_s) and point.time_from_start_s >= 0.0):
        msg = f"{where}.time_from_start={point.time_from_start_s!r} s: must be finite and >= 0"
        raise CoreError(msg)
    if point.effort:
        msg = f"{where}.effort: feed-forward effort is not supported; leave it empty"
        raise CoreError(msg)
    if len(point.positions) != joints:
        msg = f"{where}.positions: {len(point.positions)} values for {joints} joint names"
        raise CoreError(msg)
    for name, present in zip(("velocities", "accelerations"), fields, strict=True):
        values = getattr(point, name)
        if len(values) != (joints if present else 0):
            expected = f"{joints} (as in points[0])" if present else "none (as in points[0])"
            msg = f"{where}.{name}: {len(values)} values, expected {expected}"
            raise CoreError(msg)
    for name in ("positions", "velocities", "accelerations"):
        values = getattr(point, name)
        if not all(math.isfinite(v) for v in values):
            msg = f"{where}.{name}={list(values)!r}: must all be finite"
            raise CoreError(msg)


@dataclass(frozen=True)
class JointTrajectory:
    """A validated joint trajectory (see the module notes).

    Parameters
    ----------
    joint_names : sequence of str
        Distinct, non-empty joint names; the column order of every point.
    points : sequence of TrajectoryPoint
        Waypoints with strictly increasing ``time_from_start_s``; may be empty (stop).

    Raises
    ------
    CoreError
        Naming the point and field that is wrong.

    """

    joint_names: tuple[str, ...]
    points: tuple[TrajectoryPoint, ...]
    interpolation: Interpolation = field(init=False)

    def __post_init__(self) -> None:
        """Validate names, point sizes, finiteness, time order and the final rest."""
        names = tuple(self.joint_names)
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "points", tuple(self.points))
        if not names or not all(names):
            msg = f"joint_names={list(names)!r}: must be one or more non-empty names"
            raise CoreError(msg)
        if len(set(names)) != len(names):
            msg = f"joint_names={list(names)!r}: a joint is named twice"
            raise CoreError(msg)
        fields = (
            (bool(self.points[0].velocities), bool(self.points[0].accelerations))
            if self.points
            else (False, False)
        )
        if fields == (False, True):
            msg = "points[0]: accelerations without velocities; give both or velocities only"
            raise CoreError(msg)
        previous = -math.inf
        for index, point in enumerate(self.points):
            _check_point(index, point, len(names), fields)
            if point.time_from_start_s <= previous:
                msg = (
                    f"points[{index}].time_from_start={point.time_from_start_s!r} s: must be "
                    f"strictly greater than points[{index - 1}]'s {previous!r} s"
                )
                raise CoreError(msg)
            previous = point.time_from_start_s
        if self.points:
            last = self.points[-1]
            if any(v != 0.0 for v in (*last.velocities, *last.accelerations)):
                msg = (
                    f"points[{len(self.points) - 1}]: the last point must be at rest (zero "
                    f"velocities and accelerations), got {list(last.velocities)!r}, "
                    f"{list(last.accelerations)!r}"
                )
                raise CoreError(msg)
        has_velocities, has_accelerations = fields
        interpolation = Interpolation.LINEAR
        if has_velocities:
            interpolation = Interpolation.QUINTIC if has_accelerations else Interpolation.CUBIC
        object.__setattr__(self, "interpolation", interpolation)

    def for_joints(self, joints: Sequence[str]) -> JointTrajectory:
        """The same trajectory with its columns in the order of ``joints``.

        Raises
        ------
        CoreError
            A name is not in ``joints`` (unknown joint) or a joint of ``joints``
            is missing (partial goals are not accepted).

        """
        wanted = tuple(joints)
        unknown = [n for n in self.joint_names if n not in wanted]
        if unknown:
            msg = f"joint_names: {unknown!r} not controlled here (joints: {list(wanted)!r})"
            raise CoreError(msg)
        missing = [n for n in wanted if n not in self.joint_names]
        if missing:
            msg = f"joint_names: {missing!r} missing; a trajectory must cover every joint"
            raise CoreError(msg)
        if wanted == self.joint_names:
            return self
        order = [self.joint_names.index(n) for n in wanted]

        def pick(values: tuple[float, ...]) -> tuple[float, ...]:
            return tuple(values[i] for i in order) if values else ()

        points = tuple(
            TrajectoryPoint(
                p.time_from_start_s, pick(p.positions), pick(p.velocities), pick(p.accelerations)
            )
            for p in self.points
        )
        return JointTrajectory(wanted, points)


class SetPointState(NamedTuple):
    """The set-point of each joint at one sample, arrays of shape ``(joints,)``.

    Attributes
    ----------
    position : numpy.ndarray
        θ_r in rad.
    velocity : numpy.ndarray
        ω_r in rad/s.
    acceleration : numpy.ndarray
        θ̈_r in rad/s².
    trajectory_time_s : numpy.ndarray
        Time since the running trajectory's start, s (negative before it); NaN
        while no trajectory has been started.

    """

    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    trajectory_time_s: FloatArray


def _segment_coefficients(
    interpolation: Interpolation,
    duration_s: float,
    start: tuple[FloatArray, FloatArray, FloatArray],
    end: tuple[FloatArray, FloatArray, FloatArray],
) -> FloatArray:
    """Coefficients c_0 … c_5 (shape ``(6, joints)``) of p(τ) = Σ c_i τ^i on [0, T].

    Linear: p₀ + Δ τ/T. Cubic Hermite: matches p, ṗ at both ends. Quintic:
    matches p, ṗ, p̈ at both ends (Δ = p₁ − p₀).
    """
    (p0, v0, a0), (p1, v1, a1) = start, end
    t = duration_s
    c = np.zeros((_COEFFICIENTS, p0.size))
    delta = p1 - p0
    c[0] = p0
    if interpolation is Interpolation.LINEAR:
        c[1] = delta / t
    elif interpolation is Interpolation.CUBIC:
        c[1] = v0
        c[2] = (3.0 * delta / t - 2.0 * v0 - v1) / t
        c[3] = (v0 + v1 - 2.0 * delta / t) / t**2
    else:
        c[1] = v0
        c[2] = a0 / 2.0
        c[3] = (20.0 * delta - (8.0 * v1 + 12.0 * v0) * t - (3.0 * a0 - a1) * t**2) / (2.0 * t**3)
        c[4] = (-30.0 * delta + (14.0 * v1 + 16.0 * v0) * t + (3.0 * a0 - 2.0 * a1) * t**2) / (
            2.0 * t**4
        )
        c[5] = (12.0 * delta - 6.0 * (v1 + v0) * t + (a1 - a0) * t**2) / (2.0 * t**5)
    return c


def _evaluate(c: tuple[float, ...], tau: float) -> tuple[float, float, float]:
    """p, ṗ, p̈ of Σ c_i τ^i (six coefficients) at τ, by Horner's rule."""
    p = ((((c[5] * tau + c[4]) * tau + c[3]) * tau + c[2]) * tau + c[1]) * tau + c[0]
    v = (((5.0 * c[5] * tau + 4.0 * c[4]) * tau + 3.0 * c[3]) * tau + 2.0 * c[2]) * tau + c[1]
    a = ((20.0 * c[5] * tau + 12.0 * c[4]) * tau + 6.0 * c[3]) * tau + 2.0 * c[2]
    return p, v, a


class _Running:
    """A trajectory placed in time: segment k spans [knots[k], knots[k+1]) after the start.

    Sampled joint by joint with Python floats: for a handful of joints that is
    several times faster than numpy on arrays this small, and it runs every tick.
    """

    __slots__ = ("_coefficients", "_final", "_knots", "start_ns")

    def __init__(
        self, start_ns: int, knots_s: list[float], coefficients: FloatArray, final: FloatArray
    ) -> None:
        self.start_ns = start_ns
        self._knots = knots_s
        """Segment starts, s after the start: the hand-over (or before the first point), points."""
        # [joint][segment] -> (c_0, ..., c_5)
        self._coefficients = [
            [tuple(float(c) for c in segment[:, j]) for segment in coefficients]
            for j in range(coefficients.shape[2])
        ]
        self._final = [float(p) for p in final]

    def sample(self, time_ns: IntArray) -> SetPointState:
        knots = self._knots
        last = len(knots) - 1
        columns: list[tuple[float, float, float, float]] = []
        for j, t_ns in enumerate(time_ns.tolist()):
            tau = (t_ns - self.start_ns) / NS_PER_S
            if tau >= knots[last]:
                columns.append((self._final[j], 0.0, 0.0, tau))
                continue
            k = max(bisect.bisect_right(knots, tau) - 1, 0)
            columns.append((*_evaluate(self._coefficients[j][k], max(tau - knots[k], 0.0)), tau))
        position, velocity, acceleration, elapsed = (
            np.array(c) for c in zip(*columns, strict=True)
        )
        return SetPointState(position, velocity, acceleration, elapsed)


class TrajectoryFollower:
    """Set-point of a fixed set of joints from submitted trajectories (see the module notes).

    Parameters
    ----------
    joint_names : sequence of str
        The joints, in the order of every array passed in or returned.

    """

    __slots__ = ("_hold", "_joints", "_pending", "_running")

    def __init__(self, joint_names: Sequence[str]) -> None:
        self._joints = JointTrajectory(tuple(joint_names), ()).joint_names
        self._hold: FloatArray | None = None
        self._running: _Running | None = None
        self._pending: tuple[JointTrajectory, int] | None = None

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The joints, in array order."""
        return self._joints

    @property
    def has_trajectory(self) -> bool:
        """Whether a trajectory has been started (it may have ended and be holding)."""
        return self._running is not None

    def submit(self, trajectory: JointTrajectory, start_time_ns: int) -> None:
        """Queue ``trajectory`` to take over at the next :meth:`sample`.

        Parameters
        ----------
        trajectory : JointTrajectory
            Any joint order; it must name exactly this follower's joints.
        start_time_ns : int
            Start time on the sampling clock, ns; 0 means the first sample after now.

        Raises
        ------
        CoreError
            The trajectory names other joints or misses one, or the start time
            is negative; nothing changes.

        """
        if start_time_ns < 0:
            msg = f"start_time_ns={start_time_ns!r}: must be >= 0 (0 = start now)"
            raise CoreError(msg)
        self._pending = (trajectory.for_joints(self._joints), int(start_time_ns))

    def sample(self, time_ns: npt.ArrayLike, measured_position: FloatArray) -> SetPointState:
        """The set-point at ``time_ns`` (one sample time per joint), in rad, rad/s, rad/s².

        ``measured_position`` (rad, per joint) seeds the hold set-point at the
        first call only.
        """
        times = np.asarray(time_ns, dtype=np.int64)
        if times.shape != (len(self._joints),):
            msg = f"time_ns: {times.shape} values for {len(self._joints)} joints"
            raise CoreError(msg)
        if self._hold is None:
            self._hold = np.array(measured_position, dtype=np.float64)
        if self._pending is not None and int(times.max()) >= self._pending[1]:
            trajectory, start_ns = self._pending
            self._pending = None
            self._take_over(trajectory, start_ns, times, self._current(times, self._hold))
        return self._current(times, self._hold)

    def _current(self, times: IntArray, hold: FloatArray) -> SetPointState:
        if self._running is not None:
            return self._running.sample(times)
        zero = np.zeros(len(self._joints))
        return SetPointState(hold.copy(), zero, zero.copy(), np.full_like(zero, np.nan))

    def _take_over(
        self, trajectory: JointTrajectory, start_ns: int, times: IntArray, before: SetPointState
    ) -> None:
        if not trajectory.points:
            # Stop: hold where the set-point is now.
            self._hold = before.position
            self._running = None
            return
        handover_ns = int(times.max())
        start_ns = start_ns or handover_ns  # "start now": at this sample
        handover_s = (handover_ns - start_ns) / NS_PER_S
        knots = [p.time_from_start_s for p in trajectory.points]
        ends = [
            (
                np.array(p.positions),
                np.array(p.velocities or (0.0,) * len(p.positions)),
                np.array(p.accelerations or (0.0,) * len(p.positions)),
            )
            for p in trajectory.points
        ]
        method = trajectory.interpolation
        coefficients = [
            _segment_coefficients(method, knots[k + 1] - knots[k], ends[k], ends[k + 1])
            for k in range(len(knots) - 1)
        ]
        if handover_s < knots[0]:
            start = (before.position, before.velocity, before.acceleration)
            coefficients.insert(
                0, _segment_coefficients(method, knots[0] - handover_s, start, ends[0])
            )
            knots.insert(0, handover_s)
        else:
            # The first point is due already: reached at once (a step). Samples
            # older than it (another joint's later stamp set the hand-over) see it too.
            constant = np.zeros((_COEFFICIENTS, len(self._joints)))
            constant[0] = ends[0][0]
            coefficients.insert(0, constant)
            knots.insert(0, knots[0] - 1.0)
        self._running = _Running(start_ns, knots, np.stack(coefficients), ends[-1][0])


def profile_trajectory(
    setpoint: TrapezoidalProfile | StepSetPoint, joint_names: Sequence[str]
) -> JointTrajectory:
    """The set-point law as a trajectory whose interpolation reproduces it exactly.

    The trapezoid (Section 6) is piecewise quadratic with continuous position and
    velocity, so cubic Hermite points at its breakpoints 0, αT, (1−α)T and the
    final rest at T carry it exactly; times are relative to ``start_time_s``
    (stamp the trajectory with it). A step becomes one point at
    ``time_from_start`` 0 (stamp it ``time_s``). Every joint gets the same law.
    """
    joints = tuple(joint_names)
    width = len(joints)
    if isinstance(setpoint, StepSetPoint):
        target = setpoint.start_position_rad + setpoint.amplitude_rad
        return JointTrajectory(joints, (TrajectoryPoint(0.0, (target,) * width),))
    t, a = setpoint.duration_s, setpoint.alpha
    knots = (0.0, a * t, (1.0 - a) * t)
    sample = setpoint.sample(setpoint.start_time_s + np.array(knots))
    moving = [
        TrajectoryPoint(knot, (float(p),) * width, (float(v),) * width)
        for knot, p, v in zip(knots, sample.position, sample.velocity, strict=True)
    ]
    end = setpoint.start_position_rad + setpoint.displacement_rad
    rest = TrajectoryPoint(t, (end,) * width, (0.0,) * width)
    return JointTrajectory(joints, (*moving, rest))
