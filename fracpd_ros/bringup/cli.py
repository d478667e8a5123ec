"""``fracpd-bringup``'s command line: options checked before anything starts, the report."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Final

from fracpd_ros import __version__
from fracpd_ros.bag.analysis import SETTLE_S
from fracpd_ros.bringup.errors import BringupError
from fracpd_ros.bringup.processes import Interrupted, StopFlag, child_environment
from fracpd_ros.bringup.runs import LawRun, RunSpec, dts_metrics, run_law
from fracpd_ros.core import TRACKING_COLUMNS, CoreError, Law, TrackingMetrics, TrapezoidalProfile
from fracpd_ros.loop.parameters import (
    TRAJECTORY_PARAMETERS,
    Mode,
    check_range,
    defaults,
    trajectory_settings,
)
from fracpd_ros.paper import reference

if TYPE_CHECKING:
    from collections.abc import Sequence

PROG: Final = "fracpd-bringup"
DISCOVERY_RANGES: Final = ("LOCALHOST", "SUBNET", "SYSTEM_DEFAULT", "OFF")
DOMAIN_RANGE: Final = (1, 99)
"""Domain ids this tool picks from (valid for any DDS on Linux)."""
DDS_MAX_DOMAIN: Final = 232
"""The highest domain id a DDS participant may use on Linux."""
KEYS: Final = reference.TABLE4_KEYS
BAGS_FOLDER: Final = "bags"
"""Where the bags go in the work folder (``--keep-logs``) without ``--bag``."""


_HEADER: Final = f"{'law':<9}{'source':<11}" + "".join(
    f"{label:>14}" for label in TRACKING_COLUMNS.values()
)


def _row(label: str, source: str, values: dict[str, float], note: str = "") -> str:
    cells = "".join(f"{values[key]:>14.4f}" for key in KEYS)
    return f"{label:<9}{source:<11}{cells}  {note}".rstrip()


def report(
    mode: Mode,
    profile: TrapezoidalProfile,
    runs: dict[Law, LawRun],
    dts: dict[Law, TrackingMetrics],
) -> list[str]:
    """The Table-4-style comparison: each run's bag, the core's DTS, the paper's DTS row."""
    paper_case = _is_paper_case(profile)
    lines = [_HEADER]
    for law, run in runs.items():
        ours, core = run.metrics.as_dict(), dts[law].as_dict()
        worst = 100.0 * max(
            (abs(ours[k] / core[k] - 1.0) for k in KEYS if core[k] != 0.0), default=0.0
        )
        note = f"max |ROS/DTS - 1| = {worst:.3g} %"
        lines.append(_row(law.info.label, f"ROS {mode.value[:4]}", ours, note))
        lines.append(_row("", "core DTS", core))
        if paper_case:
            printed = dict(zip(KEYS, reference.TABLE4["DTS"][law], strict=True))
            lines.append(_row("", "paper DTS", printed))
    lines.append("")
    for law, run in runs.items():
        lines.append(
            f"{law.info.label}: {run.analysis.time_s.size} samples, "
            f"{run.analysis.missed_deadlines} missed deadlines, "
            f"{run.real_time_factor:.1f}x real time"
        )
    return lines


def _is_paper_case(profile: TrapezoidalProfile) -> bool:
    return (profile.alpha, profile.duration_s, profile.displacement_rad) == (
        reference.TRAJECTORY_ALPHA,
        reference.TRAJECTORY_DURATION_S,
        reference.TRAJECTORY_DISPLACEMENT_RAD,
    )


@dataclass(frozen=True)
class Options:
    """The command line, validated."""

    laws: tuple[Law, ...]
    mode: Mode
    profile: TrapezoidalProfile
    timeout_s: float
    domain_id: int
    discovery_range: str
    json: Path | None
    keep_logs: Path | None
    bag: Path | None


def build_parser() -> argparse.ArgumentParser:
    """Command-line options (defaults shown in ``--help``)."""
    parser = argparse.ArgumentParser(
        prog=PROG,
        description=(__doc__ or "").splitlines()[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument(
        "--law", choices=(*(law.value for law in Law), "all"), default="all", help="law(s) to run"
    )
    parser.add_argument(
        "--mode", choices=[m.value for m in Mode], default=Mode.LOCKSTEP.value, help="timing"
    )
    parser.add_argument(
        "--alpha", type=float, default=reference.TRAJECTORY_ALPHA, help="trapezoid α, in (0, 0.5)"
    )
    parser.add_argument(
        "--t-fin", type=float, default=reference.TRAJECTORY_DURATION_S, help="motion time, s"
    )
    parser.add_argument(
        "--theta-r",
        type=float,
        default=reference.TRAJECTORY_DISPLACEMENT_RAD,
        help="rotation, rad (nonzero)",
    )
    parser.add_argument("--json", type=Path, metavar="FILE", help="write the indexes to FILE")
    parser.add_argument(
        "--domain-id", type=int, help="ROS_DOMAIN_ID of the run, 0-232 (default: picked in 1-99)"
    )
    parser.add_argument(
        "--discovery-range",
        choices=DISCOVERY_RANGES,
        default="LOCALHOST",
        help="ROS_AUTOMATIC_DISCOVERY_RANGE of the run",
    )
    parser.add_argument("--timeout", type=float, default=120.0, help="wall-clock limit per law, s")
    parser.add_argument(
        "--keep-logs", type=Path, metavar="DIR", help="keep the nodes' logs (and bags) in DIR"
    )
    parser.add_argument(
        "--bag",
        type=Path,
        metavar="DIR",
        help="keep each law's rosbag2 bag (MCAP) as DIR/<law> (default: a temporary folder)",
    )
    return parser


def parse_options(argv: Sequence[str] | None) -> Options:
    """The validated options; an invalid one exits 2 with a message that names the flag."""
    parser = build_parser()
    args = parser.parse_args(argv)
    laws = tuple(Law) if args.law == "all" else (Law(args.law),)
    if (problem := _problem(args, laws)) is not None:
        parser.error(problem)
    low, high = DOMAIN_RANGE
    domain = low + os.getpid() % (high - low + 1) if args.domain_id is None else args.domain_id
    return Options(
        laws=laws,
        mode=Mode(args.mode),
        profile=TrapezoidalProfile(args.alpha, args.t_fin, args.theta_r),
        timeout_s=args.timeout,
        domain_id=domain,
        discovery_range=args.discovery_range,
        json=args.json,
        keep_logs=args.keep_logs,
        bag=args.bag,
    )


TRAJECTORY_FLAGS: Final = (("--alpha", "alpha"), ("--t-fin", "t_fin"), ("--theta-r", "theta_r"))
"""The options that become trajectory_node parameters, and those parameters."""


def _trajectory_problem(args: argparse.Namespace) -> str | None:
    """The first trajectory option the trajectory node would refuse, as its flag says it."""
    for flag, name in TRAJECTORY_FLAGS:
        value = getattr(args, name)
        try:
            trajectory_settings(defaults(TRAJECTORY_PARAMETERS) | {name: value})
            check_range(TRAJECTORY_PARAMETERS, name, value)
        except CoreError as exc:
            return f"{flag} {value:g}: {exc.reason}"
    if args.theta_r == 0.0:
        return "--theta-r 0: must be nonzero (a run without motion has nothing to compare)"
    return None


def _problem(args: argparse.Namespace, laws: Sequence[Law]) -> str | None:
    """What is wrong with the options, naming the flag; None if nothing."""
    if (trajectory := _trajectory_problem(args)) is not None:
        return trajectory
    domain = args.domain_id
    bags = args.bag if args.bag is not None else args.keep_logs and args.keep_logs / BAGS_FOLDER
    taken = [str(bags / law) for law in laws if bags is not None and (bags / law).exists()]
    bag_flag = "--bag" if args.bag is not None else "--keep-logs"
    checks = (
        (
            math.isfinite(args.timeout) and args.timeout > 0.0,
            f"--timeout {args.timeout:g}: must be a finite time > 0 s",
        ),
        (
            domain is None or 0 <= domain <= DDS_MAX_DOMAIN,
            f"--domain-id {domain}: must be in 0..{DDS_MAX_DOMAIN}",
        ),
        (
            args.json is None or (not args.json.is_dir() and args.json.parent.is_dir()),
            f"--json {args.json}: must be a file in an existing directory",
        ),
        *(
            (
                directory is None or not directory.exists() or directory.is_dir(),
                f"{flag} {directory}: exists and is not a directory",
            )
            for flag, directory in (("--keep-logs", args.keep_logs), ("--bag", args.bag))
        ),
        (
            not taken,
            f"{bag_flag}: {', '.join(taken)} already exist(s); a bag is never overwritten",
        ),
    )
    return next((message for ok, message in checks if not ok), None)


def _say(text: str) -> None:
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def _timing(runs: dict[Law, LawRun]) -> dict[str, dict[str, float | int]]:
    return {
        law.value: {
            "samples": int(run.analysis.time_s.size),
            "missed_deadlines": run.analysis.missed_deadlines,
            "real_time_factor": run.real_time_factor,
        }
        for law, run in runs.items()
    }


def run_laws(options: Options, stop: StopFlag, work: Path) -> dict[Law, LawRun]:
    """Run each law of ``options``; logs in ``work/<law>``, bags in ``--bag`` or there."""
    env = child_environment(options.domain_id, options.discovery_range)
    runs: dict[Law, LawRun] = {}
    for law in options.laws:
        _say(f"  {law.info.label} ...")
        spec = RunSpec(law, options.mode, options.profile, timeout_s=options.timeout_s)
        bag = (options.bag if options.bag is not None else work / BAGS_FOLDER) / law.value
        bag.parent.mkdir(parents=True, exist_ok=True)
        runs[law] = run_law(spec, env=env, log_dir=work / law.value, bag=bag, stop=stop)
    return runs


def _run_and_report(options: Options, stop: StopFlag) -> int:
    """Run the laws, print and write what they gave; the exit status."""
    profile = options.profile
    _say(
        f"{PROG}: {options.mode.value} loop in ROS 2 (ROS_DOMAIN_ID={options.domain_id}, "
        f"discovery {options.discovery_range}); trapezoid alpha={profile.alpha:g}, "
        f"t_fin={profile.duration_s:g} s, theta_r={profile.displacement_rad:g} rad, "
        f"{profile.duration_s + SETTLE_S:g} s per run"
    )
    with ExitStack() as stack:
        if options.keep_logs is not None:
            work = options.keep_logs
            work.mkdir(parents=True, exist_ok=True)
        else:
            work = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="fracpd-bringup-")))
        try:
            runs = run_laws(options, stop, work)
        except BringupError as exc:
            kept = f"\n  logs: {work}" if options.keep_logs is not None else ""
            sys.stderr.write(f"{PROG}: {exc}{kept}\n")
            return 1
    dts = {law: dts_metrics(RunSpec(law, options.mode, profile)) for law in options.laws}
    stop.check()
    _say("\n".join(report(options.mode, profile, runs, dts)))
    if options.bag is not None:
        _say(f"bags: {', '.join(str(run.analysis.bag) for run in runs.values())}")
    if options.json is not None:
        record = {
            "mode": options.mode.value,
            "ROS": {law.value: run.metrics.as_dict() for law, run in runs.items()},
            "DTS": {law.value: m.as_dict() for law, m in dts.items()},
            "timing": _timing(runs),
        }
        options.json.write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the laws through ROS and print the comparison (exit status: see the module notes)."""
    options = parse_options(argv)
    stop = StopFlag()
    previous = stop.install()
    try:
        return _run_and_report(options, stop)
    except Interrupted as exc:
        sys.stderr.write(f"{PROG}: interrupted by {exc}; nodes stopped\n")
        return 128 + exc.signum
    finally:
        stop.restore(previous)


if __name__ == "__main__":
    sys.exit(main())
