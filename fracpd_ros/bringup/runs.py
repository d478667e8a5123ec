"""One law's run through ROS: start the loop, record it, stop it, analyse the bag.

:func:`run_law` starts ``recorder_node`` (first, so it is stopped last),
``rotor_sim_node`` and ``controller_node`` (:func:`start_loop`), sends the
trajectory once the recorder listens and waits until the recorder has the run
(:func:`record_run`), stops the nodes, checks their exits, and returns the
analysis of the bag (:func:`fracpd_ros.bag.analysis.analyze_bag`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Final

from fracpd_ros import topics
from fracpd_ros.bag import BagError
from fracpd_ros.bag.analysis import SETTLE_S, analyze_bag
from fracpd_ros.bringup.errors import BringupError
from fracpd_ros.bringup.processes import Launch
from fracpd_ros.core import (
    Law,
    TrackingMetrics,
    TrapezoidalProfile,
    simulate_discrete,
    tracking_metrics,
)
from fracpd_ros.loop.parameters import (
    CONTROLLER_PARAMETERS,
    SIMULATOR_PARAMETERS,
    CommandType,
    Mode,
    controller_settings,
    defaults,
    simulator_settings,
)
from fracpd_ros.paper import reference

if TYPE_CHECKING:
    from pathlib import Path

    from fracpd_ros.aliases import ParameterValue
    from fracpd_ros.bag.analysis import RunAnalysis
    from fracpd_ros.bringup.processes import Child, StopFlag

LOCKSTEP_CLOCK_PERIOD_S: Final = 0.06
"""Sim time between /clock messages in lockstep (ten samples): the nodes run on the
state stamps and read the clock only for the watchdog and logs, and every /clock
message costs each sim-time node a wake-up."""
RECORD_MARGIN_S: Final = 0.3
"""Recorded beyond t_fin + settle, s of node time: the trajectory starts at the
controller's sample after its receipt, and a sim-time recorder's clock lags by up
to one /clock period."""


@dataclass(frozen=True)
class RunSpec:
    """One law's run: what to start and for how long.

    Attributes
    ----------
    law : Law
        The control law (Table 3 gains).
    mode : Mode
        Lockstep or real time.
    profile : TrapezoidalProfile
        The set-point.
    settle_s : float
        Recorded after t_fin, s.
    timeout_s : float
        Wall-clock limit of the run, s.
    overrides : dict
        Controller parameters replacing the defaults (e.g. ``sample_time``).

    """

    law: Law
    mode: Mode
    profile: TrapezoidalProfile
    settle_s: float = SETTLE_S
    timeout_s: float = 120.0
    overrides: dict[str, ParameterValue] = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        """Trajectory time of the run: t_fin + settle, s."""
        return self.profile.duration_s + self.settle_s

    def controller_values(self) -> dict[str, ParameterValue]:
        """The controller's parameters: defaults, Table 3 gains, the mode, the overrides."""
        return {
            **controller_values(self.law, self.mode),
            "use_sim_time": self.mode is Mode.LOCKSTEP,
            **self.overrides,
        }


@dataclass(frozen=True)
class LawRun:
    """One law's run through ROS: the bag's analysis and the run's pace."""

    analysis: RunAnalysis
    wall_s: float
    """Wall time over which the recorder's ``duration`` of node time elapsed, s."""
    real_time_factor: float
    """Node time over wall time while recording (1 in real time)."""

    @property
    def metrics(self) -> TrackingMetrics:
        """Table 4's indexes of the run."""
        return self.analysis.metrics


def controller_values(law: Law, mode: Mode) -> dict[str, ParameterValue]:
    """The controller's parameters for ``law``: defaults, Table 3 gains, the timing mode."""
    values = defaults(CONTROLLER_PARAMETERS)
    values.update(reference.TABLE3_GAINS[law].own())
    values["law"] = law.value
    values["mode"] = mode.value
    values["command_type"] = (
        CommandType.JOINT_STATE if mode is Mode.LOCKSTEP else CommandType.FLOAT64_MULTI_ARRAY
    ).value
    return values


def start_loop(spec: RunSpec, launch: Launch, bag: Path) -> Child:
    """Start the recorder (into ``bag``), the simulator and the controller; the recorder."""
    lockstep = spec.mode is Mode.LOCKSTEP
    recorder = launch.start(
        "recorder_node",
        {
            "bag": str(bag),
            "use_sim_time": lockstep,
            "ready_topics": (topics.CONTROLLER_STATE_TOPIC, topics.TRAJECTORY_TOPIC),
            "duration": spec.duration_s + RECORD_MARGIN_S,
            "duration_from": topics.TRAJECTORY_TOPIC,
        },
    )
    simulator: dict[str, ParameterValue] = {"mode": spec.mode.value}
    if lockstep:
        simulator["clock_period"] = LOCKSTEP_CLOCK_PERIOD_S
    launch.start("rotor_sim_node", simulator)
    launch.start_with_params_file(
        "controller_node", topics.CONTROLLER_NODE, spec.controller_values()
    )
    return recorder


def record_run(
    spec: RunSpec, launch: Launch, recorder: Child, stop: StopFlag, deadline: float
) -> float:
    """Send the trajectory once the recorder listens, wait until it has the run; the wall time.

    The wall time is the one the recorder measured over its span of ``duration``
    node time (its ``finished`` line). It returns as the recorder finishes: the
    loop's nodes are stopped next, and the recorder, draining, last.
    """
    recorder.wait_for_line("ready", deadline, stop, launch.children)
    launch.start(
        "trajectory_node",
        {
            "min_subscribers": 2,  # the controller and the recorder
            "alpha": spec.profile.alpha,
            "t_fin": spec.profile.duration_s,
            "theta_r": spec.profile.displacement_rad,
            "use_sim_time": spec.mode is Mode.LOCKSTEP,
            "exit_after_send": True,
        },
        may_finish=True,
    )
    recorder.wait_for_line("started", deadline, stop, launch.children)
    finished = recorder.wait_for_line("finished", deadline, stop, launch.children)
    try:
        return float(finished.split()[1])
    except (IndexError, ValueError) as exc:
        msg = f"recorder_node: {finished!r} does not give the recorded span's wall time"
        raise BringupError(msg) from exc


def run_law(
    spec: RunSpec, *, env: dict[str, str], log_dir: Path, bag: Path, stop: StopFlag
) -> LawRun:
    """Start the nodes for one law, record the run into ``bag`` (new), stop them; the run.

    Every node is stopped (the recorder last) before this returns or raises.

    Raises
    ------
    BringupError
        A node failed, a wait timed out, or the bag does not hold the run whole.
    Interrupted
        A stop signal arrived (the nodes are stopped).

    """
    deadline = time.monotonic() + spec.timeout_s
    log_dir.mkdir(parents=True, exist_ok=True)
    with Launch(env, log_dir) as launch:
        recorder = start_loop(spec, launch, bag)
        wall_s = record_run(spec, launch, recorder, stop, deadline)
    for child in launch.children:
        child.check_clean()
    try:
        analysis = analyze_bag(bag, settle_s=spec.settle_s)
    except BagError as exc:
        raise BringupError(str(exc)) from exc
    factor = (spec.duration_s + RECORD_MARGIN_S) / wall_s if wall_s > 0.0 else math.inf
    return LawRun(analysis, wall_s, factor)


def dts_metrics(spec: RunSpec) -> TrackingMetrics:
    """The core's DTS of the controller node's configuration on the simulated rotor."""
    config = controller_settings(spec.controller_values()).config
    rotor = simulator_settings(defaults(SIMULATOR_PARAMETERS)).model.rotor
    return tracking_metrics(simulate_discrete(config, spec.profile, spec.duration_s, rotor))
