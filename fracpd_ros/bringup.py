"""``fracpd-bringup``: the closed loop in ROS 2, law by law, against the core's DTS and the paper.

For each law it starts, as separate processes from the installed executables,
``rotor_sim_node``, ``controller_node`` (Table 3 gains), ``loop_monitor_node``
and, once the monitor listens, ``trajectory_node`` (the paper's trapezoid),
waits until the monitor has recorded the run from ``~/controller_state``, stops
the nodes with SIGINT, and computes the Table 4 indexes from the recorded
topic. It prints them next to the core's DTS of the same configuration
(:func:`~fracpd_ros.core.simulation.simulate_discrete`) and the paper's DTS
row, and exits 0 (1 if a run failed, 130/143 if interrupted).

DDS stays on this machine: the children get ``ROS_AUTOMATIC_DISCOVERY_RANGE=
LOCALHOST`` (unless ``--discovery-range`` widens it), no static peers, and a
``ROS_DOMAIN_ID`` of this process's choosing (unless ``--domain-id``).

In ``lockstep`` the simulator owns ``/clock``, the controller and the
trajectory node use sim time, and commands are stamped ``JointState`` (exact
attribution); in ``realtime`` everything runs on the wall clock with the
default ``Float64MultiArray`` commands. This module does not import ROS.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Final, NoReturn, TypedDict

import numpy as np
import numpy.typing as npt

from fracpd_ros import topics
from fracpd_ros.bag import BagError
from fracpd_ros.bag.analysis import analyze_bag
from fracpd_ros.core import (
    CoreError,
    SimulationResult,
    TrackingMetrics,
    TrapezoidalProfile,
    simulate_discrete,
    tracking_metrics,
)
from fracpd_ros.core.parameters import (
    CONTROLLER_PARAMETERS,
    SIMULATOR_PARAMETERS,
    CommandType,
    Mode,
    ParameterValue,
    controller_settings,
    defaults,
    simulator_settings,
)
from fracpd_ros.paper import reference

if TYPE_CHECKING:
    from collections.abc import Sequence
    from types import FrameType

FloatArray = npt.NDArray[np.float64]

LAWS: Final = reference.LAWS
LAW_NAMES: Final = {"pd": "PD", "pd_mu": "PD^mu", "pdd_half": "PDD^1/2"}
SETTLE_S: Final = reference.RUN_DURATION_S - reference.TRAJECTORY_DURATION_S
"""Recorded time after the motion ends (the paper's runs: t_fin + 0.5 s)."""
DISCOVERY_RANGES: Final = ("LOCALHOST", "SUBNET", "SYSTEM_DEFAULT", "OFF")
DOMAIN_RANGE: Final = (1, 99)
"""Domain ids this tool picks from (valid for any DDS on Linux)."""
LOCKSTEP_CLOCK_PERIOD_S: Final = 0.06
"""Sim time between /clock messages in lockstep (ten samples): the nodes run on the
state stamps and read the clock only for the watchdog and logs, and every /clock
message costs each sim-time node a wake-up."""
READY_TIMEOUT_S: Final = 60.0
STOP_TIMEOUT_S: Final = 15.0
TIME_TOLERANCE_S: Final = 1e-9
KEYS: Final = reference.TABLE4_KEYS


class BringupError(RuntimeError):
    """A run could not be completed; the message says which node and why."""


class Interrupted(Exception):  # noqa: N818 - a signal, not an error
    """SIGINT or SIGTERM arrived; carries the signal number."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class MonitorRecord(TypedDict):
    """What ``loop_monitor_node`` writes (see its module notes)."""

    joints: list[str]
    fields: list[str]
    rows: dict[str, list[list[float]]]
    received_ns: list[int]


@dataclass(frozen=True)
class LawRun:
    """One law's run through ROS: its metrics and timing."""

    metrics: TrackingMetrics
    samples: int
    missed_deadlines: int
    real_time_factor: float


def executable(name: str) -> str:
    """Path of an installed node executable.

    Looked up next to this program (``lib/fracpd_ros`` of a colcon install, or
    the venv's ``bin``), then next to the Python interpreter, then on PATH.
    """
    here = Path(sys.argv[0]).resolve().parent
    search = os.pathsep.join((str(here), str(Path(sys.executable).parent)))
    found = shutil.which(name, path=search) or shutil.which(name)
    if found is None:
        msg = f"{name}: not installed in {search} nor on PATH (run `make venv`)"
        raise BringupError(msg)
    return found


def child_environment(domain_id: int, discovery_range: str) -> dict[str, str]:
    """The current environment with the DDS scope of the run."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = discovery_range
    env.pop("ROS_LOCALHOST_ONLY", None)  # deprecated; would override the range
    if discovery_range == "LOCALHOST":
        env["ROS_STATIC_PEERS"] = ""
    return env


def _yaml_scalar(value: ParameterValue) -> str:
    """One value in the YAML that rcl's parameter parser reads (YAML 1.1 floats need a dot)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        text = repr(value)
        mantissa, _, exponent = text.partition("e")
        if "." not in mantissa:
            mantissa += ".0"
        if exponent and exponent[0] not in "+-":
            exponent = "+" + exponent
        return mantissa + ("e" + exponent if exponent else "")
    if isinstance(value, str):
        return json.dumps(value)
    return "[" + ", ".join(json.dumps(v) for v in value) + "]"


def write_parameters(path: Path, node: str, values: dict[str, ParameterValue]) -> Path:
    """A ``--params-file`` for ``node``."""
    lines = [f"{node}:", "  ros__parameters:"]
    lines += [f"    {name}: {_yaml_scalar(value)}" for name, value in values.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


def controller_values(law: str, mode: Mode) -> dict[str, ParameterValue]:
    """The controller's parameters for ``law``: defaults, Table 3 gains, the timing mode."""
    values = defaults(CONTROLLER_PARAMETERS)
    values.update({name.lower(): gain for name, gain in reference.TABLE3_GAINS[law].items()})
    values["law"] = law
    values["mode"] = mode.value
    values["command_type"] = (
        CommandType.JOINT_STATE if mode is Mode.LOCKSTEP else CommandType.FLOAT64_MULTI_ARRAY
    ).value
    return values


class Child:
    """A node process with its output in a log file (stdout piped, if asked)."""

    def __init__(
        self, name: str, argv: Sequence[str], env: dict[str, str], log_dir: Path, *, pipe: bool
    ) -> None:
        self.name = name
        self.log = log_dir / f"{name}.log"
        with self.log.open("w") as log:
            self.process = subprocess.Popen(  # noqa: S603 - our own executables, fixed argv
                list(argv),
                env=env,
                stdout=subprocess.PIPE if pipe else log,
                stderr=log,
                bufsize=0,
            )

    def wait_for_line(self, text: str, timeout_s: float) -> None:
        """Block until the child prints the line ``text`` on stdout."""
        stream = self.process.stdout
        deadline = time.monotonic() + timeout_s
        pending = b""
        # Raw reads: a buffered readline could swallow the line we wait for.
        while stream is not None and self.process.poll() is None:
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                break
            ready, _, _ = select.select([stream], [], [], min(remaining, 0.5))
            if ready:
                pending += os.read(stream.fileno(), 4096)
                if text.encode() in pending.splitlines():
                    return
        msg = f"{self.name}: did not report {text!r} within {timeout_s:g} s{self.tail()}"
        raise BringupError(msg)

    def wait(self, timeout_s: float) -> int:
        """Exit status, waiting at most ``timeout_s``."""
        try:
            return self.process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired as exc:
            msg = f"{self.name}: still running after {timeout_s:g} s{self.tail()}"
            raise BringupError(msg) from exc

    def stop(self) -> int:
        """SIGINT, then the exit status (SIGKILL if it does not stop)."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
        try:
            return self.process.wait(timeout=STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self.process.kill()
            return self.process.wait()

    def tail(self, lines: int = 15) -> str:
        """The end of the log, for error messages."""
        text = (
            self.log.read_text(errors="replace").splitlines()[-lines:] if self.log.exists() else []
        )
        return ("\n  " + "\n  ".join(text)) if text else ""


def _series(record: MonitorRecord, joint: str) -> dict[str, FloatArray]:
    fields = record["fields"]
    rows = np.array(record["rows"][joint], dtype=np.float64, ndmin=2)
    if rows.shape[1] != len(fields):
        msg = f"monitor record: rows of {joint} do not match its {len(fields)} fields"
        raise BringupError(msg)
    return {name: rows[:, i] for i, name in enumerate(fields)}


def run_metrics(record: MonitorRecord, profile: TrapezoidalProfile, duration_s: float) -> LawRun:
    """Table 4 indexes of the recorded run (its first joint), checked for lost messages."""
    columns = _series(record, record["joints"][0])
    tau = columns["trajectory_time"]
    window = tau <= duration_s + TIME_TOLERANCE_S
    samples = columns["sample"][window]
    gaps = int(np.sum(np.diff(samples) - 1.0))
    if gaps:
        msg = f"monitor record: {gaps} controller states missing in the run"
        raise BringupError(msg)
    if tau[-1] < duration_s - TIME_TOLERANCE_S:
        msg = f"monitor record: ends at {tau[-1]:g} s of the run's {duration_s:g} s"
        raise BringupError(msg)
    held = int(np.sum(columns["live"][window] == 0.0))
    if held:
        msg = (
            f"the watchdog held the joint at zero effort for {held} of {samples.size} samples "
            "(joint states arrived late: is the machine overloaded?)"
        )
        raise BringupError(msg)
    result = SimulationResult(
        time_s=tau[window],
        reference=columns["position_ref"][window],
        reference_velocity=columns["velocity_ref"][window],
        position=columns["position"][window],
        velocity=columns["velocity"][window],
        error=columns["error"][window],
        control=(columns["unsaturated"] - columns["friction"])[window],
        command=columns["effort"][window],
        motion_start_s=0.0,
        motion_end_s=profile.duration_s,
    )
    missed = columns["missed_deadlines"][window]
    received = np.array(record["received_ns"], dtype=np.float64)
    wall_s = (received[-1] - received[0]) / 1e9
    factor = float(tau[window][-1] - tau[window][0]) / wall_s if wall_s > 0 else math.inf
    return LawRun(tracking_metrics(result), int(samples.size), int(missed[-1] - missed[0]), factor)


def run_law(  # noqa: PLR0913 - the run's whole description
    law: str,
    *,
    mode: Mode,
    profile: TrapezoidalProfile,
    duration_s: float,
    env: dict[str, str],
    work: Path,
    timeout_s: float,
    bag: Path | None = None,
    overrides: dict[str, ParameterValue] | None = None,
) -> LawRun:
    """Start the nodes for ``law``, record one trajectory, stop them; the run's indexes.

    With ``bag``, ``recorder_node`` records the run into that (new) directory.
    ``overrides`` replaces controller parameters (e.g. ``sample_time``).
    """
    log_dir = work / law
    log_dir.mkdir(parents=True, exist_ok=True)
    sim_time = "true" if mode is Mode.LOCKSTEP else "false"
    params = write_parameters(
        log_dir / "controller.yaml",
        "fracpd_controller",
        {
            **controller_values(law, mode),
            "use_sim_time": mode is Mode.LOCKSTEP,
            **(overrides or {}),
        },
    )
    output = log_dir / "run.json"
    sim_args = ["--ros-args", "-p", f"mode:={mode.value}"]
    if mode is Mode.LOCKSTEP:
        sim_args += ["-p", f"clock_period:={_yaml_scalar(LOCKSTEP_CLOCK_PERIOD_S)}"]
    children = [
        Child(
            "rotor_sim_node",
            [executable("rotor_sim_node"), *sim_args],
            env,
            log_dir,
            pipe=False,
        ),
        Child(
            "controller_node",
            [executable("controller_node"), "--ros-args", "--params-file", str(params)],
            env,
            log_dir,
            pipe=False,
        ),
    ]
    monitor = Child(
        "loop_monitor_node",
        [
            executable("loop_monitor_node"),
            "--ros-args",
            "-p",
            f"output:={output}",
            "-p",
            f"duration:={_yaml_scalar(duration_s)}",
        ],
        env,
        log_dir,
        pipe=True,
    )
    children.append(monitor)
    subscribers = 1
    recorder: Child | None = None
    if bag is not None:
        recorder = Child(
            "recorder_node",
            [
                executable("recorder_node"),
                "--ros-args",
                "-p",
                f"bag:={bag}",
                "-p",
                f"use_sim_time:={sim_time}",
                "-p",
                f"ready_topics:=[{topics.CONTROLLER_STATE_TOPIC!r}, {topics.TRAJECTORY_TOPIC!r}]",
            ],
            env,
            log_dir,
            pipe=True,
        )
        children.append(recorder)
        subscribers = 2  # the controller and the recorder
    try:
        monitor.wait_for_line("ready", READY_TIMEOUT_S)
        if recorder is not None:
            recorder.wait_for_line("ready", READY_TIMEOUT_S)
        trajectory_args = [
            f"min_subscribers:={subscribers}",
            f"alpha:={_yaml_scalar(profile.alpha)}",
            f"t_fin:={_yaml_scalar(profile.duration_s)}",
            f"theta_r:={_yaml_scalar(profile.displacement_rad)}",
            f"use_sim_time:={sim_time}",
            "exit_after_send:=true",
        ]
        argv = [executable("trajectory_node"), "--ros-args"]
        for arg in trajectory_args:
            argv += ["-p", arg]
        children.append(Child("trajectory_node", argv, env, log_dir, pipe=False))
        status = monitor.wait(timeout_s)
        if status != 0:
            msg = f"loop_monitor_node: exit status {status}{monitor.tail()}"
            raise BringupError(msg)
    finally:
        # The publishers first, the recorder last: it then writes what it still
        # holds (it drains on SIGINT) and finds its topics quiet.
        order = sorted(children, key=lambda child: child is recorder)
        statuses = {child.name: child.stop() for child in order}
    for child in children:
        if statuses[child.name] != 0 or "Traceback" in child.log.read_text(errors="replace"):
            msg = f"{child.name}: exit status {statuses[child.name]}{child.tail()}"
            raise BringupError(msg)
    record: MonitorRecord = json.loads(output.read_text())
    return run_metrics(record, profile, duration_s)


def dts_metrics(
    law: str, mode: Mode, profile: TrapezoidalProfile, duration_s: float
) -> TrackingMetrics:
    """The core's DTS of the controller node's configuration on the simulated rotor."""
    config = controller_settings(controller_values(law, mode)).config
    rotor = simulator_settings(defaults(SIMULATOR_PARAMETERS)).model.rotor
    return tracking_metrics(simulate_discrete(config, profile, duration_s, rotor))


_HEADER: Final = f"{'law':<9}{'source':<11}" + "".join(
    f"{label:>14}" for label in ("e_max [rad]", "e_mean [rad]", "M*_max [Nm]", "E_s [N2m2s]")
)


def _row(label: str, source: str, values: dict[str, float], note: str = "") -> str:
    cells = "".join(f"{values[key]:>14.4f}" for key in KEYS)
    return f"{label:<9}{source:<11}{cells}  {note}".rstrip()


def report(
    mode: Mode,
    profile: TrapezoidalProfile,
    runs: dict[str, LawRun],
    dts: dict[str, TrackingMetrics],
) -> list[str]:
    """The Table-4-style comparison."""
    paper_case = _is_paper_case(profile)
    lines = [_HEADER]
    for law, run in runs.items():
        ours, core = run.metrics.as_dict(), dts[law].as_dict()
        worst = max(abs(ours[k] / core[k] - 1.0) for k in KEYS if core[k] != 0.0) * 100.0
        lines.append(
            _row(
                LAW_NAMES[law], f"ROS {mode.value[:4]}", ours, f"max |ROS/DTS - 1| = {worst:.3g} %"
            )
        )
        lines.append(_row("", "core DTS", core))
        if paper_case:
            printed = dict(zip(KEYS, reference.TABLE4["DTS"][law], strict=True))
            lines.append(_row("", "paper DTS", printed))
    lines.append("")
    for law, run in runs.items():
        lines.append(
            f"{LAW_NAMES[law]}: {run.samples} samples, {run.missed_deadlines} missed deadlines, "
            f"{run.real_time_factor:.1f}x real time"
        )
    return lines


def bag_report(profile: TrapezoidalProfile, from_bags: dict[str, TrackingMetrics]) -> list[str]:
    """Table-4 rows computed from the recorded bags, next to the paper's DTS row."""
    lines = [_HEADER]
    paper_case = _is_paper_case(profile)
    for law, metrics in from_bags.items():
        lines.append(_row(LAW_NAMES[law], "bag", metrics.as_dict()))
        if paper_case:
            lines.append(
                _row("", "paper DTS", dict(zip(KEYS, reference.TABLE4["DTS"][law], strict=True)))
            )
    return lines


def _report_bags(directory: Path, laws: Sequence[str], profile: TrapezoidalProfile) -> bool:
    """Analyse the bag of each law and print the table; False (and why) if one cannot be read."""
    try:
        from_bags = {law: analyze_bag(directory / law).metrics for law in laws}
    except BagError as exc:
        sys.stderr.write(f"fracpd-bringup: --bag: {exc}\n")
        return False
    _say(f"\nFrom the bags in {directory}:")
    _say("\n".join(bag_report(profile, from_bags)))
    return True


def _is_paper_case(profile: TrapezoidalProfile) -> bool:
    return (profile.alpha, profile.duration_s, profile.displacement_rad) == (
        reference.TRAJECTORY_ALPHA,
        reference.TRAJECTORY_DURATION_S,
        reference.TRAJECTORY_DISPLACEMENT_RAD,
    )


def _parse(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="fracpd-bringup", description=__doc__.splitlines()[0] if __doc__ else None
    )
    parser.add_argument("--law", choices=(*LAWS, "all"), default="all", help="law(s) to run")
    parser.add_argument("--mode", choices=[m.value for m in Mode], default=Mode.LOCKSTEP.value)
    parser.add_argument(
        "--alpha", type=float, default=reference.TRAJECTORY_ALPHA, help="trapezoid α"
    )
    parser.add_argument(
        "--t-fin", type=float, default=reference.TRAJECTORY_DURATION_S, help="motion time, s"
    )
    parser.add_argument(
        "--theta-r", type=float, default=reference.TRAJECTORY_DISPLACEMENT_RAD, help="rotation, rad"
    )
    parser.add_argument("--json", type=Path, help="write the indexes to this file")
    parser.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID of the run (default: picked)")
    parser.add_argument(
        "--discovery-range",
        choices=DISCOVERY_RANGES,
        default="LOCALHOST",
        help="ROS_AUTOMATIC_DISCOVERY_RANGE of the run",
    )
    parser.add_argument("--timeout", type=float, default=120.0, help="wall-clock limit per law, s")
    parser.add_argument("--keep-logs", type=Path, help="keep the nodes' logs in this directory")
    parser.add_argument(
        "--bag",
        type=Path,
        metavar="DIR",
        help="record each law's run as a rosbag2 bag DIR/<law> (MCAP) and report from the bags",
    )
    args = parser.parse_args(argv)
    low, high = DOMAIN_RANGE
    if args.domain_id is None:
        args.domain_id = low + os.getpid() % (high - low + 1)
    elif not 0 <= args.domain_id <= 232:  # noqa: PLR2004 - the DDS limit on Linux
        parser.error(f"--domain-id {args.domain_id}: must be in 0..232")
    return args


def _say(text: str) -> None:
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def _interrupt(signum: int, _frame: FrameType | None) -> NoReturn:
    # Once: further signals must not cut the clean-up (stopping the nodes) short.
    for other in (signal.SIGINT, signal.SIGTERM):
        signal.signal(other, signal.SIG_IGN)
    raise Interrupted(signum)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the laws through ROS, print the comparison; 0 on success, 1 on failure."""
    args = _parse(argv)
    mode = Mode(args.mode)
    try:
        profile = TrapezoidalProfile(args.alpha, args.t_fin, args.theta_r)
    except CoreError as exc:
        sys.stderr.write(f"fracpd-bringup: {exc}\n")
        return 2
    laws = LAWS if args.law == "all" else (args.law,)
    duration_s = profile.duration_s + SETTLE_S
    env = child_environment(args.domain_id, args.discovery_range)
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, _interrupt)
    work = args.keep_logs or Path(tempfile.mkdtemp(prefix="fracpd-bringup-"))
    _say(
        f"fracpd-bringup: {mode.value} loop in ROS 2 (ROS_DOMAIN_ID={args.domain_id}, "
        f"discovery {args.discovery_range}); trapezoid alpha={profile.alpha:g}, "
        f"t_fin={profile.duration_s:g} s, theta_r={profile.displacement_rad:g} rad, "
        f"{duration_s:g} s per run"
    )
    runs: dict[str, LawRun] = {}
    if args.bag is not None and (
        taken := [str(args.bag / law) for law in laws if (args.bag / law).exists()]
    ):
        sys.stderr.write(f"fracpd-bringup: --bag: {', '.join(taken)} already exist\n")
        return 2
    try:
        for law in laws:
            _say(f"  {LAW_NAMES[law]} ...")
            runs[law] = run_law(
                law,
                mode=mode,
                profile=profile,
                duration_s=duration_s,
                env=env,
                work=work,
                timeout_s=args.timeout,
                bag=None if args.bag is None else args.bag / law,
            )
    except Interrupted as exc:
        sys.stderr.write(f"fracpd-bringup: interrupted by {exc}; nodes stopped\n")
        return 128 + exc.signum
    except BringupError as exc:
        sys.stderr.write(f"fracpd-bringup: {exc}\n  logs: {work}\n")
        return 1
    dts = {law: dts_metrics(law, mode, profile, duration_s) for law in laws}
    _say("\n".join(report(mode, profile, runs, dts)))
    if args.bag is not None and not _report_bags(args.bag, laws, profile):
        return 1
    if args.json is not None:
        record = {
            "mode": mode.value,
            "ROS": {law: run.metrics.as_dict() for law, run in runs.items()},
            "DTS": {law: m.as_dict() for law, m in dts.items()},
            "timing": {
                law: {
                    "samples": run.samples,
                    "missed_deadlines": run.missed_deadlines,
                    "real_time_factor": run.real_time_factor,
                }
                for law, run in runs.items()
            },
        }
        args.json.write_text(json.dumps(record, indent=2))
    if args.keep_logs is None:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
