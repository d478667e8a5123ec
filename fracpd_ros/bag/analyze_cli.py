"""``fracpd-analyze BAG [BAG ...]``: Table 4 and Figures 16–20 from recorded runs.

Per bag: the law and gains it was recorded with, and e_max, e_mean, M*_max,
E_s computed from ``/fracpd_controller/controller_state`` as ``fracpd-paper``
defines them (see :mod:`fracpd_ros.bag.analysis`).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from fracpd_ros.bag.analysis import SETTLE_S, RunAnalysis, analyze_bag
from fracpd_ros.bag.errors import BagError
from fracpd_ros.core import TRACKING_COLUMNS

if TYPE_CHECKING:
    from collections.abc import Sequence

CSV_HEADER = ("time_s", "position_ref_rad", "position_rad", "error_rad", "effort_nm")


def build_parser() -> argparse.ArgumentParser:
    """Command-line options."""
    parser = argparse.ArgumentParser(
        prog="fracpd-analyze",
        description="Table 4 metrics (e_max, e_mean, M*_max, E_s) and Figures 16-20 of "
        "runs recorded by recorder_node (rosbag2 bags, MCAP or sqlite3).",
    )
    parser.add_argument("bags", nargs="+", type=Path, metavar="BAG", help="bag directories")
    parser.add_argument("--json", type=Path, metavar="FILE", help="write the metrics as JSON")
    parser.add_argument("--plots", type=Path, metavar="DIR", help="write the figures as PNG")
    parser.add_argument("--csv", type=Path, metavar="DIR", help="write each run's time series")
    parser.add_argument("--joint", help="joint to analyse (default: the first)")
    parser.add_argument(
        "--t-fin", type=float, metavar="S", help="motion duration t_fin, s (default: from the bag)"
    )
    parser.add_argument(
        "--settle",
        type=float,
        default=SETTLE_S,
        metavar="S",
        help=f"run time after t_fin, s (default {SETTLE_S:g}, as Table 4)",
    )
    return parser


def run_names(runs: Sequence[RunAnalysis]) -> list[str]:
    """A unique name per run: the bag's directory name, or its path where names repeat."""
    names = [run.bag.name for run in runs]
    return [str(run.bag) if names.count(n) > 1 else n for run, n in zip(runs, names, strict=True)]


def render(runs: Sequence[RunAnalysis]) -> str:
    """The metrics of every run as a text table, with the law and gains of each."""
    names = run_names(runs)
    width = max(len(n) for n in names) + 2
    header = (
        f"{'bag':<{width}}"
        + "".join(f"{label:>14}" for label in TRACKING_COLUMNS.values())
        + "  law"
    )
    lines = [header]
    for name, run in zip(names, runs, strict=True):
        values = run.metrics.as_dict()
        cells = "".join(f"{values[key]:>14.4f}" for key in TRACKING_COLUMNS)
        lines.append(f"{name:<{width}}{cells}  {run.label}")
    lines.append("")
    for name, run in zip(names, runs, strict=True):
        note = f"; {run.parameter_changes} parameter changes while recording" * bool(
            run.parameter_changes
        )
        lines.append(
            f"{name}: joint {run.joint}, {run.time_s.size} samples over 0..{run.run_end_s:g} s, "
            f"t_fin = {run.motion_end_s:g} s from {run.motion_source}{note}"
        )
    return "\n".join(lines)


def as_json(runs: Sequence[RunAnalysis]) -> dict[str, dict[str, dict[str, object]]]:
    """``{"table4": {run: {e_max, e_mean, m_max, e_s}}, "runs": {run: {bag, law, ...}}}``."""
    names = run_names(runs)
    return {
        "table4": {n: dict(r.metrics.as_dict()) for n, r in zip(names, runs, strict=True)},
        "runs": {
            n: {
                "bag": str(r.bag),
                "law": r.law.value if r.law is not None else None,
                "label": r.label,
                "joint": r.joint,
                "samples": int(r.time_s.size),
                "t_fin_s": r.motion_end_s,
                "t_fin_source": r.motion_source,
                "run_end_s": r.run_end_s,
                "parameter_changes": r.parameter_changes,
            }
            for n, r in zip(names, runs, strict=True)
        },
    }


def write_csv(directory: Path, runs: Sequence[RunAnalysis]) -> list[Path]:
    """One CSV per run in ``directory``: time (s), θ_r, θ, e_θ (rad), M*_r (N·m)."""
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for name, run in zip(run_names(runs), runs, strict=True):
        path = directory / f"{name.replace('/', '_').strip('_')}.csv"
        table = np.column_stack((run.time_s, run.position_ref, run.position, run.error, run.effort))
        np.savetxt(path, table, delimiter=",", header=",".join(CSV_HEADER), comments="", fmt="%.9g")
        written.append(path)
    return written


def _check_options(args: argparse.Namespace) -> str | None:
    """What is wrong with the options, naming the flag; None if nothing."""
    if args.t_fin is not None and not (math.isfinite(args.t_fin) and args.t_fin >= 0.0):
        return f"--t-fin {args.t_fin:g}: must be a finite time >= 0 s (0: a step)"
    if not (math.isfinite(args.settle) and args.settle >= 0.0):
        return f"--settle {args.settle:g}: must be a finite time >= 0 s"
    for option, directory in (("--plots", args.plots), ("--csv", args.csv)):
        if directory is not None and directory.exists() and not directory.is_dir():
            return f"{option} {directory}: exists and is not a directory"
    if args.json is not None and not args.json.parent.is_dir():
        return f"--json {args.json}: no directory {args.json.parent}"
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``fracpd-analyze``: 0 if every bag was analysed, 1 if one failed."""
    args = build_parser().parse_args(argv)
    if (problem := _check_options(args)) is not None:
        print(f"fracpd-analyze: {problem}", file=sys.stderr)
        return 2
    started = time.perf_counter()
    runs: list[RunAnalysis] = []
    failed = 0
    for bag in args.bags:
        try:
            runs.append(
                analyze_bag(bag, joint=args.joint, motion_end_s=args.t_fin, settle_s=args.settle)
            )
        except BagError as exc:
            print(f"fracpd-analyze: {exc}", file=sys.stderr)
            failed += 1
    if not runs:
        return 1
    print(render(runs))
    try:
        if args.json is not None:
            args.json.write_text(json.dumps(as_json(runs), indent=2) + "\n", encoding="utf-8")
            print(f"wrote {args.json}")
        if args.csv is not None:
            print(f"wrote {len(write_csv(args.csv, runs))} CSV files to {args.csv}")
        if args.plots is not None:
            from fracpd_ros.bag.plots import write_figures  # noqa: PLC0415 - matplotlib is slow

            print(f"wrote {len(write_figures(args.plots, runs))} figures to {args.plots}")
    except OSError as exc:
        print(f"fracpd-analyze: {exc.filename}: {exc.strerror}", file=sys.stderr)
        return 1
    print(f"done in {time.perf_counter() - started:.1f} s")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
