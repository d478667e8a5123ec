"""``fracpd-tune``: a dimensionless set on an equal-overshoot locus, its gains and params-file."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from fracpd_ros.core import DIMENSIONLESS, CoreError, Law
from fracpd_ros.tuning._cli import fail
from fracpd_ros.tuning.errors import TuningError
from fracpd_ros.tuning.loci import FIXED, FREE, check_overshoot, pd_overshoot_pct, tune
from fracpd_ros.tuning.params import node_parameters, summary, write_params_file

if TYPE_CHECKING:
    from collections.abc import Sequence

    from fracpd_ros.core import Gains
    from fracpd_ros.tuning.loci import TunedSet

PROG = "fracpd-tune"
_UNITS = {"kd": "N*m*s/rad", "khd": "N*m*s^0.5/rad", "kfd": "N*m*s^mu/rad", "mu": "(order)"}


def build_parser() -> argparse.ArgumentParser:
    """Command-line options."""
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Solve phi (pd_mu, given mu) or zeta (pdd_half, given psi; pd) so that "
        "the exact-CTS step overshoot meets a target, or take the set as given; with --kp "
        "and --inertia also the gains (Eqs. 11-13) and a ROS 2 params-file for "
        "controller_node. Example: fracpd-tune --law pdd_half --psi 2 --overshoot 13.5 "
        "--kp 0.25 --inertia 1.04e-3 --json",
    )
    parser.add_argument("--law", required=True, choices=[law.value for law in Law])
    parser.add_argument("--mu", type=float, help="pd_mu: fractional order in [0, 2]")
    parser.add_argument("--psi", type=float, help="pdd_half: half-derivative parameter >= 0")
    parser.add_argument("--phi", type=float, help="pd_mu: take phi as given (no target)")
    parser.add_argument("--zeta", type=float, help="pd, pdd_half: take zeta as given (no target)")
    target = parser.add_mutually_exclusive_group()
    target.add_argument("--overshoot", type=float, metavar="PCT", help="target overshoot in %%")
    target.add_argument(
        "--as-pd-zeta", type=float, metavar="X", help="target: the overshoot of PD with zeta = X"
    )
    parser.add_argument("--kp", type=float, help="proportional gain K_p, N*m/rad")
    parser.add_argument("--inertia", type=float, help="rotor inertia J, kg*m^2")
    parser.add_argument(
        "--search-max", type=float, help="upper end of the phi/zeta search (default 8 / 2)"
    )
    parser.add_argument(
        "--yaml", type=Path, metavar="FILE", help="write the controller_node params-file here"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    return parser


def _inputs(args: argparse.Namespace) -> tuple[Law, float | None, float | None, float | None]:
    """The law, its fixed and free parameter, and the target, checked against each other."""
    law = Law(args.law)
    fixed_name, free_name = FIXED[law], FREE[law]
    for name in DIMENSIONLESS:
        if getattr(args, name) is not None and name not in (fixed_name, free_name):
            msg = f"--{name}: law {law.value} has no parameter {name}"
            raise TuningError(msg)
    if fixed_name is not None and getattr(args, fixed_name) is None:
        msg = f"--{fixed_name}: required for law {law.value}"
        raise TuningError(msg)
    target = None
    if args.overshoot is not None:
        target = check_overshoot(args.overshoot)
    elif args.as_pd_zeta is not None:
        target = pd_overshoot_pct(args.as_pd_zeta)
    free = getattr(args, free_name)
    if (free is None) == (target is None):
        msg = f"give either --{free_name} or a target (--overshoot or --as-pd-zeta)"
        raise TuningError(msg)
    if (args.kp is None) != (args.inertia is None):
        msg = "--kp and --inertia: give both (for the dimensional gains) or neither"
        raise TuningError(msg)
    if args.yaml is not None and args.kp is None:
        msg = "--yaml: needs --kp and --inertia (the file holds dimensional gains)"
        raise TuningError(msg)
    fixed = None if fixed_name is None else getattr(args, fixed_name)
    return law, fixed, free, target


def _gains(result: TunedSet, args: argparse.Namespace) -> Gains | None:
    if args.kp is None:
        return None
    try:
        return result.tuning.gains(args.kp, args.inertia)
    except CoreError as exc:
        raise TuningError(str(exc)) from exc


def _text(result: TunedSet, gains: Gains | None, args: argparse.Namespace) -> str:
    tuning, m = result.tuning, result.metrics
    target = "" if result.target_pct is None else f" (target {result.target_pct:.4f} %)"
    lines = [
        f"law {tuning.law.value}: "
        + ", ".join(
            f"{name} = {getattr(tuning, name):.6g}" for name in tuning.law.info.dimensionless
        ),
        (
            f"step (exact CTS): overshoot {m.overshoot_pct:.4f} %{target}, settling time "
            f"{m.settling_time:.3f}, rise time {m.rise_time:.3f}, settling energy "
            f"{m.settling_energy:.3f} (dimensionless)"
        ),
    ]
    if gains is not None:
        own = ", ".join(
            f"{name} = {getattr(gains, name):.6g} {_UNITS[name]}" for name in gains.law.info.gains
        )
        lines.append(f"gains for kp = {gains.kp:g} N*m/rad, J = {args.inertia:g} kg*m^2: {own}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``fracpd-tune``."""
    args = build_parser().parse_args(argv)
    try:
        law, fixed, free, target = _inputs(args)
        result = tune(law, fixed=fixed, free=free, target_pct=target, search_max=args.search_max)
        gains = _gains(result, args)
        if args.yaml is not None and gains is not None:
            write_params_file(args.yaml, node_parameters(gains, args.inertia))
    except TuningError as exc:
        return fail(PROG, str(exc))
    except OSError as exc:
        return fail(PROG, f"--yaml {args.yaml}: {exc}", code=1)
    if args.json:
        record = summary(result.tuning, gains, args.inertia) | {
            "overshoot_pct": result.metrics.overshoot_pct,
            "target_overshoot_pct": result.target_pct,
            "settling_time": result.metrics.settling_time,
            "rise_time": result.metrics.rise_time,
            "settling_energy": result.metrics.settling_energy,
        }
        # NaN (an index that is undefined) is not JSON: null instead.
        undefined = [k for k, v in record.items() if isinstance(v, float) and math.isnan(v)]
        print(json.dumps(record | dict.fromkeys(undefined)))
    else:
        print(_text(result, gains, args))
    if args.yaml is not None and not args.json:
        print(f"wrote {args.yaml}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
