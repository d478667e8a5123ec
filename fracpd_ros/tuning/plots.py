"""PNG figures of the tuning tools: maps (Figures 3–6), loci (7–8), Bode plots."""

from __future__ import annotations

import matplotlib as mpl

mpl.use("Agg")

from typing import TYPE_CHECKING, Final

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.patches import Patch

from fracpd_ros.core import Law
from fracpd_ros.paper import reference as ref
from fracpd_ros.tuning.frequency import unwrapped_phase_deg
from fracpd_ros.tuning.maps import INDEXES

if TYPE_CHECKING:
    from pathlib import Path

    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from fracpd_ros.tuning.frequency import LawResponse
    from fracpd_ros.tuning.loci import Locus
    from fracpd_ros.tuning.maps import StepMap

SYMBOLS: Final = {"mu": r"$\mu$", "phi": r"$\varphi$", "zeta": r"$\zeta$", "psi": r"$\psi$"}
INDEX_LABELS: Final = {
    "settling_time": (3, r"dimensionless settling time (2 %) $t_{s,ad}$"),
    "rise_time": (4, r"dimensionless rise time (10–90 %) $t_{r,ad}$"),
    "overshoot_pct": (5, "overshoot [%]"),
    "settling_energy": (6, r"dimensionless settling energy $E_{s,ad}$"),
}
"""Figure number in the paper and axis label of each index."""
ENERGY_PERCENTILE = 95.0
"""The settling-energy plots are clipped here: E_s,ad grows without bound near μ = 2."""
_MASK_COLOURS = ListedColormap(["0.55", "#f3c98b"])


def _save(fig: Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _clipped(step_map: StepMap, name: str) -> tuple[np.ndarray, str]:
    values = np.array(getattr(step_map, name))
    if name != "settling_energy" or not np.any(np.isfinite(values)):
        return values, ""
    cap = float(np.nanpercentile(values, ENERGY_PERCENTILE))
    return np.minimum(values, cap), f" (clipped at {cap:.3g})"


def _contour(step_map: StepMap, name: str, path: Path) -> Path:
    grid = step_map.grid
    values, note = _clipped(step_map, name)
    first_name, second_name = grid.names
    number, label = INDEX_LABELS[name]
    fig, ax = plt.subplots(figsize=(7, 5))
    # Unstable points grey, stable-but-unsettled light orange, under the contours.
    category = np.where(~step_map.stable, 0.0, np.where(~step_map.settled, 1.0, np.nan))
    ax.pcolormesh(
        grid.first, grid.second, category.T, cmap=_MASK_COLOURS, vmin=0, vmax=1, shading="nearest"
    )
    if np.any(np.isfinite(values)):
        filled = ax.contourf(grid.first, grid.second, values.T, levels=20, cmap="viridis")
        fig.colorbar(filled, ax=ax, label=label)
    ax.legend(
        handles=[
            Patch(color="0.55", label="unstable"),
            Patch(color="#f3c98b", label=r"not settled by $t_{ad}$ = 60"),
        ],
        loc="upper right",
        fontsize=8,
    )
    ax.set_xlabel(f"{SYMBOLS[first_name]} [-]")
    ax.set_ylabel(f"{SYMBOLS[second_name]} [-]")
    ax.set_title(f"Figure {number}: {grid.law.info.tex}, {label}{note}", fontsize=9)
    return _save(fig, path)


def _surface(step_map: StepMap, name: str, path: Path) -> Path:
    grid = step_map.grid
    values, note = _clipped(step_map, name)
    first_name, second_name = grid.names
    number, label = INDEX_LABELS[name]
    first, second = np.meshgrid(grid.first, grid.second, indexing="ij")
    fig = plt.figure(figsize=(7, 5.5))
    ax = fig.add_subplot(projection="3d")
    # NaN (unstable or unsettled) cells are left out of the surface.
    ax.plot_surface(first, second, values, cmap="viridis", linewidth=0, antialiased=False)
    ax.set_xlabel(f"{SYMBOLS[first_name]} [-]")
    ax.set_ylabel(f"{SYMBOLS[second_name]} [-]")
    ax.set_zlabel(label, fontsize=8)
    ax.set_title(
        f"Figure {number}: {grid.law.info.tex}{note}; gaps: unstable or not settled",
        fontsize=9,
    )
    return _save(fig, path)


def map_figures(step_map: StepMap, out_dir: Path) -> list[Path]:
    """Surface and contour PNG of each index, ``<law>_<index>_{surface,contour}.png``."""
    law = step_map.grid.law.value
    written = []
    for name in INDEXES:
        written.append(_surface(step_map, name, out_dir / f"{law}_{name}_surface.png"))
        written.append(_contour(step_map, name, out_dir / f"{law}_{name}_contour.png"))
    return written


def _table_points(law: Law) -> tuple[list[float], list[float], list[str]]:
    """The printed sets of Table 1 (μ, φ) or Table 2 (ζ, ψ), in the map's axis order."""
    table = ref.TABLE1 if law is Law.PD_MU else ref.TABLE2
    marks = "′" if law is Law.PD_MU else "″"
    return (
        [row[0] for row in table.values()],
        [row[1] for row in table.values()],
        [key[0] + marks for key in table],
    )


def loci_figure(loci: list[Locus], path: Path) -> Path:
    """Figure 7 (PD^μ, φ over μ) or 8 (PDD^{1/2}, ψ over ζ) with the tables' sets."""
    law = loci[0].law
    fig, ax = plt.subplots(figsize=(6.5, 5))
    for locus in loci:
        label = f"as PD$_{{{locus.pd_zeta:g}}}$ ({locus.target_pct:.2f} %)"
        if law is Law.PD_MU:
            ax.plot(locus.fixed, locus.free, label=label)
        else:
            ax.plot(locus.free, locus.fixed, label=label)
    first, second, names = _table_points(law)
    ax.plot(first, second, "ko", ms=4)
    for x, y, name in zip(first, second, names, strict=True):
        ax.annotate(name, (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8)
    axes = ("mu", "phi") if law is Law.PD_MU else ("zeta", "psi")
    ax.set_xlabel(f"{SYMBOLS[axes[0]]} [-]")
    ax.set_ylabel(f"{SYMBOLS[axes[1]]} [-]")
    number = 7 if law is Law.PD_MU else 8
    ax.set_title(f"Figure {number}: {law.info.tex} loci of equal overshoot", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def _bode_axes(title: str) -> tuple[Figure, Axes, Axes]:
    fig, (magnitude, phase) = plt.subplots(2, 1, sharex=True, figsize=(7.5, 6.5))
    magnitude.set_title(title, fontsize=9)
    magnitude.set_ylabel("magnitude [dB]")
    phase.set_ylabel("phase [deg]")
    phase.set_xlabel(r"$\omega$ [rad/s]")
    for ax in (magnitude, phase):
        ax.set_xscale("log")
        ax.grid(alpha=0.3, which="both")
    return fig, magnitude, phase


def bode_figures(responses: dict[str, LawResponse], out_dir: Path) -> list[Path]:
    """``bode_controller.png`` (C) and ``bode_open_loop.png`` (L); dashed: as implemented."""
    written = []
    fig, magnitude, phase = _bode_axes(
        "controller C: continuous (solid); sampled at Ts (dashed): GL filter of n terms, "
        "velocity path = Tustin derivative"
    )
    for law, r in responses.items():
        colour, label = Law(law).info.colour, Law(law).info.tex
        magnitude.plot(
            r.omega_rad_s, 20 * np.log10(np.abs(r.controller)), color=colour, label=label
        )
        magnitude.plot(
            r.omega_rad_s,
            20 * np.log10(np.abs(r.controller_implemented)),
            color=colour,
            ls="--",
            label=f"{label} implemented (static stiffness {r.effective_stiffness:.3g} N·m/rad)",
        )
        phase.plot(r.omega_rad_s, unwrapped_phase_deg(r.controller, 0.0), color=colour)
        phase.plot(
            r.omega_rad_s, unwrapped_phase_deg(r.controller_implemented, 0.0), color=colour, ls="--"
        )
    magnitude.set_ylabel("|C| [dB re 1 N·m/rad]")
    magnitude.legend(fontsize=7)
    written.append(_save(fig, out_dir / "bode_controller.png"))
    fig, magnitude, phase = _bode_axes(
        "open loop L = C/(J s²): continuous (solid), implemented (dashed)"
    )
    for law, r in responses.items():
        colour, label = Law(law).info.colour, Law(law).info.tex
        for values, style, margins, kind in (
            (r.open_loop, "-", r.margins, "cont."),
            (r.open_loop_implemented, "--", r.margins_implemented, "impl."),
        ):
            magnitude.plot(
                r.omega_rad_s,
                20 * np.log10(np.abs(values)),
                color=colour,
                ls=style,
                label=(
                    f"{label} {kind}: ω_c {margins.crossover_rad_s:.1f} rad/s, "
                    f"PM {margins.phase_margin_deg:.1f}°"
                ),
            )
            phase.plot(r.omega_rad_s, unwrapped_phase_deg(values, -180.0), color=colour, ls=style)
            magnitude.axvline(margins.crossover_rad_s, color=colour, ls=style, lw=0.6)
    magnitude.axhline(0.0, color="black", lw=0.6)
    phase.axhline(-180.0, color="black", lw=0.6)
    magnitude.legend(fontsize=7)
    written.append(_save(fig, out_dir / "bode_open_loop.png"))
    return written
