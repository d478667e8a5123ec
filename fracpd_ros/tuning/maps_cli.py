"""``fracpd-maps``: the paper's step-index maps and equal-overshoot loci (Figures 3–8)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from fracpd_ros.tuning._cli import ProgressBar, fail, output_dir
from fracpd_ros.tuning.errors import TuningError
from fracpd_ros.tuning.evaluation import default_workers, positive_int
from fracpd_ros.tuning.loci import PD_EQUIVALENT_ZETAS, equal_overshoot_loci
from fracpd_ros.tuning.maps import AXES, AXIS_MAX, PAPER_STEPS, MapGrid, axis_values, compute_map

if TYPE_CHECKING:
    from collections.abc import Sequence

    from fracpd_ros.tuning.loci import Locus
    from fracpd_ros.tuning.maps import StepMap

PROG = "fracpd-maps"


def build_parser() -> argparse.ArgumentParser:
    """Command-line options."""
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Settling time, rise time, overshoot and settling energy of the unit step "
        "(exact CTS) over the paper's grids: PD^mu over mu x phi, PDD^1/2 over zeta x psi. "
        "Writes <law>_maps.npz, surface and contour PNGs per index, and the loci of "
        "overshoot equal to PD with zeta = 0.6 ... 1.4 (<law>_loci.npz/.png).",
    )
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory")
    parser.add_argument(
        "--law",
        nargs="+",
        choices=[law.value for law in AXES],
        default=[law.value for law in AXES],
        help="which maps (default: both)",
    )
    for law, (first, second) in AXES.items():
        for name, step in ((first, PAPER_STEPS[0]), (second, PAPER_STEPS[1])):
            parser.add_argument(
                f"--{name}-step",
                type=float,
                default=step,
                metavar="STEP",
                help=f"grid step of {name} for {law.value} (paper: {step:g})",
            )
    parser.add_argument(
        "--workers",
        type=int,
        default=default_workers(),
        help="worker processes (default: the CPUs available)",
    )
    parser.add_argument("--no-plots", action="store_true", help="write the .npz files only")
    parser.add_argument("--no-loci", action="store_true", help="skip the loci of Figures 7-8")
    return parser


def _save_loci(loci: list[Locus], path: Path) -> None:
    np.savez_compressed(
        path,
        law=np.array(loci[0].law.value),
        pd_zeta=np.array([locus.pd_zeta for locus in loci]),
        target_pct=np.array([locus.target_pct for locus in loci]),
        fixed=loci[0].fixed,
        free=np.array([locus.free for locus in loci]),
    )


def _describe(step_map: StepMap) -> str:
    count = step_map.stable.size
    return (
        f"{step_map.grid.law.value}: {count} simulations in {step_map.elapsed_s:.1f} s "
        f"({step_map.simulations_per_s:.0f}/s); {count - int(step_map.stable.sum())} unstable, "
        f"{int(step_map.stable.sum() - step_map.settled.sum())} stable but not settled"
    )


def _grids(args: argparse.Namespace) -> list[MapGrid]:
    """The grid of each law asked for (a TuningError names a bad step)."""
    grids = []
    for law in args.law:
        names = AXES[next(m for m in AXES if m.value == law)]
        steps = [getattr(args, f"{name}_step") for name in names]
        for name, step in zip(names, steps, strict=True):
            try:
                axis_values(name, step)
            except TuningError as exc:
                msg = f"--{name}-step {step:g}: must be in (0, {AXIS_MAX[name]:g}]"
                raise TuningError(msg) from exc
        grids.append(MapGrid.regular(law, *steps))
    positive_int("--workers", args.workers)
    return grids


def _run(args: argparse.Namespace, grids: list[MapGrid], out: Path) -> list[Path]:
    written: list[Path] = []
    for grid in grids:
        law = grid.law.value
        bar = ProgressBar(law, grid.shape[0] * grid.shape[1])
        step_map = compute_map(grid, workers=args.workers, progress=bar)
        bar.close()
        print(_describe(step_map))
        step_map.save(out / f"{law}_maps.npz")
        written.append(out / f"{law}_maps.npz")
        loci = [] if args.no_loci else equal_overshoot_loci(step_map, workers=args.workers)
        if loci:
            _save_loci(loci, out / f"{law}_loci.npz")
            written.append(out / f"{law}_loci.npz")
            zetas = ", ".join(f"{z:g}" for z in PD_EQUIVALENT_ZETAS)
            print(f"{law}: loci of overshoot as PD with zeta = {zetas}")
        if not args.no_plots:
            from fracpd_ros.tuning.plots import loci_figure, map_figures  # noqa: PLC0415 - slow import

            written += map_figures(step_map, out)
            if loci:
                written.append(loci_figure(loci, out / f"{law}_loci.png"))
    return written


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``fracpd-maps``."""
    args = build_parser().parse_args(argv)
    try:
        grids = _grids(args)  # every option checked before any folder is made
        out = output_dir(args.out)
        written = _run(args, grids, out)
    except TuningError as exc:
        return fail(PROG, str(exc))
    except OSError as exc:
        return fail(PROG, f"--out {args.out}: {exc}", code=1)
    print(f"wrote {len(written)} files to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
