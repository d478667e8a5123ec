"""``fracpd-paper``: the paper's Tables 1–4 recomputed, side by side with the printed values."""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from fracpd_ros.core import PAPER_SAMPLE_TIME_S, TRACKING_COLUMNS, Law
from fracpd_ros.paper import reference as ref
from fracpd_ros.paper.tables import (
    GainTable,
    Reproduction,
    Table,
    deviation_pct,
    energy_integral,
    reduction_pct,
    reproduce,
    trajectory_runs,
)

if TYPE_CHECKING:
    from collections.abc import Sequence

_STEP_COLUMNS = (
    ("settling_energy", "E_s,ad"),
    ("settling_time", "t_s,ad"),
    ("rise_time", "t_r,ad"),
    ("overshoot_pct", "OS %"),
)


def _cell(computed: float, printed: float, digits: int, *, points: bool = False) -> str:
    """Ours, printed, and the deviation in % (or in points, for a percentage)."""
    if points:
        dev_text = f"{computed - printed:+5.2f}pt"
    else:
        dev = deviation_pct(computed, printed)
        dev_text = "   n/a" if math.isnan(dev) else f"{dev:+6.1f}%"
    return f"{computed:>{digits + 5}.{digits}f} {printed:>{digits + 5}.{digits}f} {dev_text}"


def _step_table(title: str, params: tuple[str, str], rows: Table, printed: Table) -> list[str]:
    header = f"{'set':<4}{params[0]:>6}{params[1]:>6}" + "".join(
        f"{label + ' ours/paper/dev':>27}" for _, label in _STEP_COLUMNS
    )
    lines = [title, header]
    for key, row in rows.items():
        text = f"{key:<4}{row[params[0]]:>6.2f}{row[params[1]]:>6.2f}"
        for name, _ in _STEP_COLUMNS:
            text += "  " + _cell(row[name], printed[key][name], 2, points=name == "overshoot_pct")
        lines.append(text)
    return lines


def _gain_table(computed: GainTable, printed: GainTable) -> list[str]:
    lines = [
        (
            f"Table 3 - gains for Kp = 0.25 Nm/rad, J = {ref.TUNING_INERTIA_KGM2:.5g} kg m^2 "
            "(ours / paper / dev)"
        ),
        "omega_n [rad/s]  " + _cell(computed["omega_n"], printed["omega_n"], 3),
    ]
    for law in ("pd", "pdd_half", "pd_mu"):
        ours: dict[str, float] = computed[law]
        paper: dict[str, float] = printed[law]
        label = Law(law).info.label
        lines += [f"{label:<8} {k:<4}    " + _cell(v, paper[k], 5) for k, v in ours.items()]
    return lines


def _tracking_table(computed: dict[str, Table], printed: dict[str, Table]) -> list[str]:
    header = f"{'law':<9}{'model':<6}" + "".join(
        f"{label + ' ours/paper/dev':>30}" for label in TRACKING_COLUMNS.values()
    )
    lines = [
        (
            "Table 4 - trapezoid alpha = 0.2, t_fin = 1 s, theta_r = 80 rad "
            "(e_mean over 0..t_fin; E_s = sum of M*_r^2 at Ts = 6 ms over 1.5 s)"
        ),
        header,
    ]
    for law in ref.LAWS:
        for model in ("CTS", "DTS"):
            row, paper = computed[model][law], printed[model][law]
            cells = "".join("  " + _cell(row[k], paper[k], 3) for k in TRACKING_COLUMNS)
            lines.append(f"{law.info.label:<9}{model:<6}{cells}")
    lines.append("")
    for model in ("CTS", "DTS"):
        parts = []
        for law in (Law.PDD_HALF, Law.PD_MU):
            ours = reduction_pct(computed[model], law)
            paper_value = reduction_pct(printed[model], law)
            parts.append(f"{law.info.label} {ours:+.1f}% (paper {paper_value:+.1f}%)")
        lines.append(f"e_max against PD, {model}: " + ", ".join(parts))
    return lines


def render(result: Reproduction) -> str:
    """The four tables as text, with the deviation of each value in %."""
    c, p = result.computed, result.printed
    lines = _step_table(
        "Table 1 - PD^mu, exact CTS, unit step (E_s,ad: sample sum at h = 0.02; printed only)",
        ("mu", "phi"),
        c["table1"],
        p["table1"],
    )
    lines += [
        "",
        *_step_table(
            "Table 2 - PDD^1/2, exact CTS, unit step (E_s,ad: sample sum at h = 0.02)",
            ("zeta", "psi"),
            c["table2"],
            p["table2"],
        ),
    ]
    lines += ["", *_gain_table(c["table3"], p["table3"])]
    lines += ["", *_tracking_table(c["table4"], p["table4"])]
    integral = energy_integral("pd")
    lines.append(
        f"E_s check, PD CTS: integral of M*_r^2 dt = {integral:.4f} N2m2s; / Ts = 6 ms: "
        f"{integral / PAPER_SAMPLE_TIME_S:.3f} (Table 4: {ref.TABLE4['CTS']['pd'][3]}): "
        "Table 4's E_s is the sum of squared torque samples, not the integral"
    )
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    """Command-line options."""
    parser = argparse.ArgumentParser(
        prog="fracpd-paper",
        description="Recompute Tables 1-4 of Bruzzone, Fanghella, Baggetta (2020) and show "
        "them next to the printed values with the deviation of each.",
    )
    parser.add_argument("--json", type=Path, metavar="FILE", help="write the tables as JSON")
    parser.add_argument(
        "--plots", type=Path, metavar="DIR", help="write Figures 9-13, 16 and 17 as PNG files"
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``fracpd-paper``."""
    args = build_parser().parse_args(argv)
    if args.plots is not None and args.plots.exists() and not args.plots.is_dir():
        print(f"fracpd-paper: --plots {args.plots}: exists and is not a directory", file=sys.stderr)
        return 2
    if args.json is not None and not args.json.parent.is_dir():
        print(f"fracpd-paper: --json {args.json}: no directory {args.json.parent}", file=sys.stderr)
        return 2
    started = time.perf_counter()
    runs = trajectory_runs()
    result = reproduce(runs)
    print(render(result))
    if args.json is not None:
        try:
            args.json.write_text(json.dumps(result.computed, indent=2) + "\n", encoding="utf-8")
        except OSError as exc:
            print(f"fracpd-paper: --json {args.json}: {exc.strerror}", file=sys.stderr)
            return 1
        print(f"wrote {args.json}")
    if args.plots is not None:
        from fracpd_ros.paper.plots import write_figures  # noqa: PLC0415 - matplotlib is slow to import

        try:
            written = write_figures(args.plots, runs)
        except OSError as exc:
            print(f"fracpd-paper: --plots {args.plots}: {exc.strerror}", file=sys.stderr)
            return 1
        print(f"wrote {len(written)} figures to {args.plots}")
    print(f"done in {time.perf_counter() - started:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
