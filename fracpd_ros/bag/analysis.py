"""A recorded run as the paper measures it: Table 4's indexes from a bag.

The controller's ``/fracpd_controller/controller_state``
(:mod:`fracpd_ros.loop.controller_state`) gives, per sample, the time since the
trajectory started (``trajectory_time``, τ), θ_r, θ, e_θ and the published
M*_r (``effort``). The run is the samples with 0 <= τ <= the run's end (t_fin +
``settle_s``, the paper's 1 s motion + 0.5 s), and
:func:`fracpd_ros.core.tracking_metrics_from_series` gives e_max, e_mean (over
0 <= τ <= t_fin), m_max and e_s (Σ M*_r² over the run's samples), as
``fracpd-paper`` computes them. ``fracpd-bringup`` reports its runs through
this module too, so a recorded run has one set of numbers.

A run is refused (:class:`~fracpd_ros.bag.BagError`, saying why) unless the bag
holds it whole and as controlled: its first sample at its start, no update
missing or repeated up to its end (the ``sample`` counter), and no sample at
which the watchdog held the joint at zero effort (``live`` = 0).

t_fin comes from, in this order: the caller; the trajectory recorded on
``/fracpd_controller/joint_trajectory`` (its last ``time_from_start``); the
trajectory node's parameters in the bag's ``custom_data``; the set-point itself
(the last sample with ω_r ≠ 0). A step (t_fin = 0) averages e_mean over the whole
run. The law and its gains come from the controller's parameters in ``custom_data``
(see ``recorder_node``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Final

import numpy as np

from fracpd_ros import topics
from fracpd_ros.bag.custom_data import parameter_changes, run_parameters
from fracpd_ros.bag.errors import BagError
from fracpd_ros.bag.series import NS_PER_S, BagSeries, load_messages, load_series
from fracpd_ros.core import (
    GAIN_SYMBOLS,
    PAPER_SETTLE_S,
    CoreError,
    Law,
    TrackingMetrics,
    tracking_metrics_from_series,
)
from fracpd_ros.loop.controller_state import StateField, column_joint, column_name
from fracpd_ros.loop.parameters import Profile, controller_gains

if TYPE_CHECKING:
    from collections.abc import Mapping
    from pathlib import Path

    from fracpd_ros.aliases import BoolArray, FloatArray, ParameterValue
    from fracpd_ros.core import Gains

STATE_TOPIC: Final = topics.CONTROLLER_STATE_TOPIC
TRAJECTORY_TOPIC: Final = topics.TRAJECTORY_TOPIC
CONTROLLER_NODE: Final = topics.node_path(topics.CONTROLLER_NODE)
TRAJECTORY_NODE: Final = topics.node_path(topics.TRAJECTORY_NODE)
SETTLE_S: Final = PAPER_SETTLE_S
"""Run time after t_fin, s: Table 4's runs are the 1 s motion and 0.5 s of settling."""
TIME_TOLERANCE_S: Final = 1e-9
LATE_START_SAMPLES: Final = 0.5
"""A run's first sample is its start (τ = 0, the trajectory's hand-over); one later than this
many sample periods means the recorder joined late or lost the run's first state."""
RESTING_SPEED_FRACTION: Final = 1e-9
"""|ω_r| below this fraction of its peak counts as at rest (t_fin from the set-point)."""


@dataclass(frozen=True, slots=True)
class RunAnalysis:
    """One joint's run from one bag, with its Table 4 indexes.

    Attributes
    ----------
    bag : pathlib.Path
        The bag.
    joint : str
        The joint analysed.
    law : Law or None
        Control law, None if the bag does not say.
    label : str
        The law and its gains, e.g. ``PD  Kp=0.25 Kd=0.03236``.
    parameter_changes : int
        Controller parameter changes during the recording.
    time_s : numpy.ndarray
        τ of each sample of the run, s since the trajectory started.
    position_ref, position, error, effort : numpy.ndarray
        θ_r, θ (rad), e_θ = θ_r − θ (rad) and M*_r (N·m) at each sample.
    motion_end_s : float
        t_fin, s (0 for a step).
    run_end_s : float
        End of the run, s.
    motion_source : str
        Where t_fin comes from.
    metrics : TrackingMetrics
        e_max (rad), e_mean (rad), m_max (N·m), e_s (N²·m²).
    missed_deadlines : int
        Controller periods skipped during the run (0 if the bag does not count them).
    phases : tuple of float
        (end of the acceleration, start of the deceleration), s, or () if unknown.

    """

    bag: Path
    joint: str
    law: Law | None
    label: str
    parameter_changes: int
    time_s: FloatArray
    position_ref: FloatArray
    position: FloatArray
    error: FloatArray
    effort: FloatArray
    motion_end_s: float
    run_end_s: float
    motion_source: str
    metrics: TrackingMetrics
    missed_deadlines: int = 0
    phases: tuple[float, ...] = field(default=())


@dataclass(frozen=True, slots=True)
class _Motion:
    end_s: float
    source: str
    phases: tuple[float, ...] = ()


def _gains(parameters: Mapping[str, ParameterValue] | None) -> Gains | None:
    if parameters is None:
        return None
    try:
        return controller_gains(parameters)
    except CoreError:
        return None


def gains_label(gains: Gains) -> str:
    """``PDD^1/2  Kp=0.25 Kd=0.03527 Khd=0.127``: the law and the gains it uses."""
    text = " ".join(f"{GAIN_SYMBOLS[name]}={value:.4g}" for name, value in gains.own().items())
    return f"{gains.law.info.label}  {text}"


def _recorded_motion(path: Path, series: BagSeries) -> _Motion | None:
    if TRAJECTORY_TOPIC not in series.info.topics:
        return None
    messages = load_messages(path, TRAJECTORY_TOPIC)
    if not messages or not messages[0][1].points:
        return None
    times = [
        int(p.time_from_start.sec) + int(p.time_from_start.nanosec) / NS_PER_S
        for p in messages[0][1].points
    ]
    # The trapezoid's points are its breakpoints 0, αT, (1−α)T, T.
    phases = (times[1], times[2]) if len(times) == 4 else ()  # noqa: PLR2004
    return _Motion(times[-1], f"{TRAJECTORY_TOPIC} (last time_from_start)", phases)


def _parameter_motion(parameters: Mapping[str, ParameterValue] | None) -> _Motion | None:
    """t_fin from the trajectory node's ``profile``, ``t_fin`` and ``alpha`` parameters."""
    if parameters is None:
        return None
    source = f"{TRAJECTORY_NODE} parameters"
    profile, t_fin, alpha = (parameters.get(k) for k in ("profile", "t_fin", "alpha"))
    if profile == Profile.STEP.value:
        return _Motion(0.0, source)
    if profile == Profile.TRAPEZOID.value and isinstance(t_fin, float) and isinstance(alpha, float):
        return _Motion(t_fin, source, (alpha * t_fin, (1.0 - alpha) * t_fin))
    return None


def _setpoint_motion(tau: FloatArray, velocity_ref: FloatArray) -> _Motion:
    speed = np.abs(np.where(np.isfinite(tau), velocity_ref, 0.0))
    # Rounding leaves ~1e-14 rad/s after the end of an 80 rad move: not motion.
    moving = np.nonzero(speed > RESTING_SPEED_FRACTION * np.max(speed, initial=0.0))[0]
    end = float(tau[moving[-1]]) if moving.size else 0.0
    return _Motion(end, "set-point (last sample with velocity_ref != 0)")


def _column(series: BagSeries, joint: str, name: StateField) -> FloatArray:
    return series.topic(STATE_TOPIC).column(column_name(joint, name))


def _check_complete(  # noqa: PLR0913 - the run, and where it lies in the bag
    path: Path,
    series: BagSeries,
    joint: str,
    in_run: BoolArray,
    tau_run: FloatArray,
    *,
    run_end_s: float,
) -> None:
    """Raise unless the run starts at its start, no update is lost or repeated, none held."""
    spacing = float(np.median(np.diff(tau_run))) if tau_run.size > 1 else 0.0
    if tau_run.size < 2 or tau_run[0] > LATE_START_SAMPLES * spacing + TIME_TOLERANCE_S:  # noqa: PLR2004
        first = tau_run[0] if tau_run.size else math.nan
        msg = (
            f"bag {path}: the run's first recorded sample is at τ = {first:.4g} s, not at its "
            "start (τ = 0): the recorder joined after the run began, or lost its first state"
        )
        raise BagError(msg)
    columns = series.topic(STATE_TOPIC).columns
    count = columns.get(column_name(joint, StateField.SAMPLE))
    if count is not None:
        steps = np.diff(count[in_run])
        if repeated := int(np.sum(steps <= 0.0)):
            msg = f"bag {path}: {repeated} controller states of the run are repeated in the bag"
            raise BagError(msg)
        missing = int(np.sum(steps - 1.0))
        # States lost at the end of the run leave no gap inside it: compare the last one
        # with the next update recorded, counting only the lost updates due by run end.
        last = int(np.nonzero(in_run)[0][-1])
        if last + 1 < count.size and (tail := count[last + 1] - count[last] - 1.0) > 0.0:
            due = math.floor((run_end_s - tau_run[-1] + TIME_TOLERANCE_S) / spacing)
            missing += min(int(tail), due)
        if missing:
            msg = f"bag {path}: {missing} controller states of the run are missing from the bag"
            raise BagError(msg)
    live = columns.get(column_name(joint, StateField.LIVE))
    if live is not None and (held := int(np.sum(live[in_run] == 0.0))):
        msg = (
            f"bag {path}: the watchdog held {joint} at zero effort for {held} of "
            f"{tau_run.size} samples of the run (its joint states came late or not at all)"
        )
        raise BagError(msg)


def _missed_deadlines(series: BagSeries, joint: str, in_run: BoolArray) -> int:
    """Periods the controller skipped during the run, from its running count."""
    missed = series.topic(STATE_TOPIC).columns.get(column_name(joint, StateField.MISSED_DEADLINES))
    if missed is None:
        return 0
    run = missed[in_run]
    return int(run[-1] - run[0]) if np.all(np.isfinite(run[[0, -1]])) else 0


def _joint(series: BagSeries, joint: str | None) -> str:
    joints = list(dict.fromkeys(column_joint(c) for c in series.topic(STATE_TOPIC).columns))
    if joint is None:
        if not joints:
            msg = f"bag {series.info.path}: {STATE_TOPIC} holds no labelled joint rows"
            raise BagError(msg)
        return joints[0]
    if joint not in joints:
        msg = f"bag {series.info.path}: no joint {joint!r} in {STATE_TOPIC} (joints: {joints})"
        raise BagError(msg)
    return joint


def analyze_bag(
    path: Path,
    *,
    joint: str | None = None,
    motion_end_s: float | None = None,
    settle_s: float = SETTLE_S,
) -> RunAnalysis:
    """Table 4's indexes of the run recorded in the bag at ``path`` (see the module notes).

    Parameters
    ----------
    path : pathlib.Path
        Bag directory (closed, or killed: read up to its last flush).
    joint : str, optional
        Joint to analyse; default the first in the controller state.
    motion_end_s : float, optional
        t_fin, s, overriding what the bag says.
    settle_s : float
        Run time after t_fin, s (>= 0).

    Raises
    ------
    BagError
        The bag lacks the controller state, the run is incomplete, or holds
        non-finite samples (the message says which).

    """
    if not (math.isfinite(settle_s) and settle_s >= 0.0):
        msg = f"settle_s = {settle_s!r}: must be a finite time >= 0 s"
        raise BagError(msg)
    series = load_series(path, [STATE_TOPIC])
    chosen = _joint(series, joint)
    tau = _column(series, chosen, StateField.TRAJECTORY_TIME)
    parameters = run_parameters(series.info)
    controller = parameters.get(CONTROLLER_NODE)
    motion = (
        _Motion(motion_end_s, "given")
        if motion_end_s is not None
        else _recorded_motion(path, series)
        or _parameter_motion(parameters.get(TRAJECTORY_NODE))
        or _setpoint_motion(tau, _column(series, chosen, StateField.VELOCITY_REF))
    )
    run_end = motion.end_s + settle_s
    started = np.isfinite(tau)
    if not np.any(started):
        msg = f"bag {path}: no sample after a trajectory started (trajectory_time is NaN)"
        raise BagError(msg)
    if float(np.max(tau[started])) < run_end - TIME_TOLERANCE_S:
        msg = (
            f"bag {path}: the recording ends at τ = {np.max(tau[started]):.4g} s, before the "
            f"run's end t_fin + settle = {run_end:.4g} s"
        )
        raise BagError(msg)
    in_run = started & (tau >= -TIME_TOLERANCE_S) & (tau <= run_end + TIME_TOLERANCE_S)
    tau_run = tau[in_run]
    _check_complete(path, series, chosen, in_run, tau_run, run_end_s=run_end)
    error, effort = (
        _column(series, chosen, StateField.ERROR)[in_run],
        _column(series, chosen, StateField.EFFORT)[in_run],
    )
    if motion.end_s > 0.0:
        window = tau_run <= motion.end_s + TIME_TOLERANCE_S
    else:
        window = np.ones_like(tau_run, dtype=bool)  # a step: average over the whole run
    try:
        metrics = tracking_metrics_from_series(error, effort, window)
    except CoreError as exc:
        msg = f"bag {path}: {exc} (joint {chosen}, {tau_run.size} samples of the run)"
        raise BagError(msg) from exc
    gains = _gains(controller)
    if gains is not None:
        law: Law | None = gains.law
        label = gains_label(gains)
    else:
        law = None
        label = f"{path.name} (the bag names no control law)"
    return RunAnalysis(
        bag=path,
        joint=chosen,
        law=law,
        label=label,
        parameter_changes=sum(1 for c in parameter_changes(series.info) if c[1] == CONTROLLER_NODE),
        time_s=tau_run,
        position_ref=_column(series, chosen, StateField.POSITION_REF)[in_run],
        position=_column(series, chosen, StateField.POSITION)[in_run],
        error=error,
        effort=effort,
        motion_end_s=motion.end_s,
        run_end_s=run_end,
        motion_source=motion.source,
        metrics=metrics,
        missed_deadlines=_missed_deadlines(series, chosen, in_run),
        phases=motion.phases,
    )
