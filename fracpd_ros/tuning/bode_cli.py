"""``fracpd-bode``: Bode data of the three laws, continuous and as implemented, and a fair PD."""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fracpd_ros.core import (
    PAPER_INERTIA_KGM2,
    PAPER_MEMORY,
    PAPER_SAMPLE_TIME_S,
    CoreError,
    RotorParameters,
)
from fracpd_ros.paper import reference as ref
from fracpd_ros.paper.tables import paper_dts_config
from fracpd_ros.tuning._cli import fail, output_dir
from fracpd_ros.tuning.baseline import dts_rows
from fracpd_ros.tuning.errors import TuningError
from fracpd_ros.tuning.frequency import law_response

if TYPE_CHECKING:
    from collections.abc import Sequence

    from fracpd_ros.tuning.baseline import DtsRow
    from fracpd_ros.tuning.frequency import LawResponse

PROG = "fracpd-bode"
_TABLE4 = ("e_max", "e_mean", "m_max", "e_s")
_SERIES = (
    "omega_rad_s",
    "controller",
    "controller_implemented",
    "open_loop",
    "open_loop_implemented",
)


def build_parser() -> argparse.ArgumentParser:
    """Command-line options."""
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Bode plots of C and of the open loop C/(J s^2) for PD, PD^mu (a') and "
        "PDD^1/2 (e''), continuous and as implemented (GL filter of n terms at Ts, ZOH, "
        "velocity-based D term), with crossover and phase margin (bode_summary.json, "
        "bode_data.npz, PNGs); the static stiffness the "
        "truncated GL filter adds; and Table 4's DTS next to a PD tuned to the same "
        "effective stiffness.",
    )
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory")
    parser.add_argument("--kp", type=float, default=ref.KP_NM_PER_RAD, help="K_p, N*m/rad")
    parser.add_argument(
        "--tuning-inertia",
        type=float,
        default=ref.TUNING_INERTIA_KGM2,
        help="J used to turn the dimensionless sets into gains (Table 3's), kg*m^2",
    )
    parser.add_argument(
        "--inertia",
        type=float,
        default=PAPER_INERTIA_KGM2,
        help="plant J, kg*m^2 (the bench's; K_f 1.45e-3 N*m*s/rad, compensated)",
    )
    parser.add_argument("--sample-time", type=float, default=PAPER_SAMPLE_TIME_S, help="Ts, s")
    parser.add_argument("--memory", type=int, default=PAPER_MEMORY, help="GL filter terms n")
    parser.add_argument(
        "--no-plots", action="store_true", help="write bode_summary.json and bode_data.npz only"
    )
    parser.add_argument(
        "--no-dts",
        action="store_true",
        help="skip the DTS runs (always the paper's setup: K_p 0.25, Ts 6 ms, n 6)",
    )
    return parser


def _check(args: argparse.Namespace) -> None:
    """Raise a :class:`TuningError` naming the first invalid option."""
    for flag, value in (
        ("--kp", args.kp),
        ("--tuning-inertia", args.tuning_inertia),
        ("--inertia", args.inertia),
        ("--sample-time", args.sample_time),
    ):
        if not (math.isfinite(value) and value > 0.0):
            msg = f"{flag} {value:g}: must be finite and > 0"
            raise TuningError(msg)
    if args.memory < 1:
        msg = f"--memory {args.memory}: must be an integer >= 1"
        raise TuningError(msg)


def _responses(args: argparse.Namespace) -> dict[str, LawResponse]:
    responses: dict[str, LawResponse] = {}
    try:
        rotor = RotorParameters(inertia_kgm2=args.inertia)
    except CoreError as exc:
        raise TuningError(str(exc)) from exc
    for law, tuning in ref.TRAJECTORY_TUNINGS.items():
        try:
            gains = tuning.gains(args.kp, args.tuning_inertia)
            config = replace(
                paper_dts_config(gains), sample_time_s=args.sample_time, memory=args.memory
            )
        except CoreError as exc:
            raise TuningError(str(exc)) from exc
        responses[law] = law_response(config, rotor)
    return responses


def _save_data(responses: dict[str, LawResponse], path: Path) -> None:
    """``<law>_<series>`` arrays: omega_rad_s and the four complex responses."""
    arrays = {f"{law}_{name}": getattr(r, name) for law, r in responses.items() for name in _SERIES}
    np.savez_compressed(path, **arrays)


def _law_record(r: LawResponse) -> dict[str, float]:
    return {
        "crossover_rad_s": r.margins.crossover_rad_s,
        "phase_margin_deg": r.margins.phase_margin_deg,
        "crossover_implemented_rad_s": r.margins_implemented.crossover_rad_s,
        "phase_margin_implemented_deg": r.margins_implemented.phase_margin_deg,
        "gl_dc_gain": r.gl_dc_gain,
        "added_stiffness_nm_per_rad": r.added_stiffness,
        "effective_stiffness_nm_per_rad": r.effective_stiffness,
    }


def _dts_record(row: DtsRow) -> dict[str, Any]:
    return {
        "law": row.gains.law.value,
        "kp": row.gains.kp,
        "kd": row.gains.kd,
        "khd": row.gains.khd,
        "kfd": row.gains.kfd,
        "mu": row.gains.mu,
        "effective_stiffness_nm_per_rad": row.effective_stiffness,
        "computed": row.metrics.as_dict(),
        "printed": None if row.printed is None else dict(zip(_TABLE4, row.printed, strict=True)),
    }


def _render(responses: dict[str, LawResponse], rows: list[DtsRow]) -> str:
    lines = [
        (
            f"{'law':<10}{'w_c cont':>10}{'PM cont':>9}{'w_c impl':>10}{'PM impl':>9}"
            f"{'GL DC gain':>12}{'added K':>9}{'K_eff':>8}   (rad/s, deg, s^-a, N*m/rad)"
        )
    ]
    for law, r in responses.items():
        lines.append(
            f"{law:<10}{r.margins.crossover_rad_s:>10.2f}{r.margins.phase_margin_deg:>9.1f}"
            f"{r.margins_implemented.crossover_rad_s:>10.2f}"
            f"{r.margins_implemented.phase_margin_deg:>9.1f}{r.gl_dc_gain:>12.4f}"
            f"{r.added_stiffness:>9.4f}{r.effective_stiffness:>8.4f}"
        )
    if rows:
        lines += ["", "DTS, the paper's setup (Table 4's units): ours | Table 4"]
        lines.append(f"{'row':<22}{'K_eff':>7}" + "".join(f"{k:>16}" for k in _TABLE4))
        for row in rows:
            computed = row.metrics.as_dict()
            printed = ["-"] * 4 if row.printed is None else [f"{v:.3f}" for v in row.printed]
            cells = [f"{computed[k]:>8.3f} | {p:>5}" for k, p in zip(_TABLE4, printed, strict=True)]
            lines.append(f"{row.label:<22}{row.effective_stiffness:>7.3f}" + "".join(cells))
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``fracpd-bode``."""
    args = build_parser().parse_args(argv)
    try:
        _check(args)  # every option checked before any folder is made
        out = output_dir(args.out)
        responses = _responses(args)
        rows = [] if args.no_dts else dts_rows()
        summary = {
            "laws": {law: _law_record(r) for law, r in responses.items()},
            "sample_time_s": args.sample_time,
            "memory": args.memory,
            "dts": {row.label: _dts_record(row) for row in rows},
        }
        (out / "bode_summary.json").write_text(json.dumps(summary, indent=2) + "\n", "utf-8")
        _save_data(responses, out / "bode_data.npz")
        written = [out / "bode_summary.json", out / "bode_data.npz"]
        if not args.no_plots:
            from fracpd_ros.tuning.plots import bode_figures  # noqa: PLC0415 - slow import

            written += bode_figures(responses, out)
    except TuningError as exc:
        return fail(PROG, str(exc))
    except OSError as exc:
        return fail(PROG, f"--out {args.out}: {exc}", code=1)
    print(_render(responses, rows))
    print(f"wrote {len(written)} files to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
