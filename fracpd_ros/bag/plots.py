"""Figures like the paper's 16–20, drawn from recorded runs (matplotlib, Agg).

Every figure stacks θ, e_θ and M*_r against the time since the trajectory
started, the runs overlaid in the paper's colours (PD green, PD^μ red, PDD^{1/2}
blue, set-point black; runs of the same law get different line styles):
the whole run (as Figures 16–18), the acceleration phase (Figure 19) and the
deceleration phase (Figure 20) zoomed.
"""

from __future__ import annotations

import matplotlib as mpl

mpl.use("Agg")

from typing import TYPE_CHECKING, Final

import matplotlib.pyplot as plt

if TYPE_CHECKING:
    from collections.abc import Sequence
    from pathlib import Path

    from fracpd_ros.bag.analysis import RunAnalysis

UNKNOWN_LAW_COLOUR: Final = "tab:gray"
LINE_STYLES: Final = ("-", "--", ":", "-.")
ZOOM_MARGIN: Final = 0.5
"""Zoomed windows extend by this fraction of the phase's length on each side."""
_AXES: Final = (r"$\theta$ [rad]", r"$e_\theta$ [rad]", r"$M^*_r$ [N m]")


def _style(runs: Sequence[RunAnalysis]) -> list[tuple[str, str]]:
    """Colour and line style of each run."""
    seen: dict[str, int] = {}
    styles = []
    for run in runs:
        law = run.law.value if run.law is not None else ""
        count = seen.get(law, 0)
        seen[law] = count + 1
        colour = run.law.info.colour if run.law is not None else UNKNOWN_LAW_COLOUR
        styles.append((colour, LINE_STYLES[count % len(LINE_STYLES)]))
    return styles


def _label(run: RunAnalysis) -> str:
    law = run.law.info.tex if run.law is not None else "?"
    return f"{law}: {run.bag.name}"


def _figure(
    runs: Sequence[RunAnalysis], window: tuple[float, float], title: str, path: Path
) -> Path:
    fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    start, end = window
    first = runs[0]
    shown = (first.time_s >= start) & (first.time_s <= end)
    axes[0].plot(first.time_s[shown], first.position_ref[shown], color="black", label="set-point")
    for run, (colour, style) in zip(runs, _style(runs), strict=True):
        shown = (run.time_s >= start) & (run.time_s <= end)
        t = run.time_s[shown]
        for axis, values in zip(axes, (run.position, run.error, run.effort), strict=True):
            axis.plot(t, values[shown], color=colour, linestyle=style, label=_label(run))
    for ax, ylabel in zip(axes, _AXES, strict=True):
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[2].set_xlabel("time since the trajectory start t [s]")
    axes[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _zoom(low: float, high: float) -> tuple[float, float]:
    margin = ZOOM_MARGIN * (high - low)
    return max(0.0, low - margin), high + margin


def write_figures(directory: Path, runs: Sequence[RunAnalysis]) -> list[Path]:
    """Write the figures of ``runs`` into ``directory`` (created if missing); the paths.

    The zoomed phases are drawn when the first run's trajectory is a trapezoid
    whose breakpoints are known.
    """
    directory.mkdir(parents=True, exist_ok=True)
    end = max(run.run_end_s for run in runs)
    written = [
        _figure(runs, (0.0, end), "Recorded runs: angle, error, torque", directory / "runs.png")
    ]
    first = runs[0]
    if len(first.phases) == 2:  # noqa: PLR2004 - (acceleration end, deceleration start)
        accelerated, decelerating = first.phases
        written.append(
            _figure(
                runs,
                _zoom(0.0, accelerated),
                "Acceleration phase (zoom, as Figure 19)",
                directory / "acceleration.png",
            )
        )
        written.append(
            _figure(
                runs,
                _zoom(decelerating, first.motion_end_s),
                "Deceleration phase (zoom, as Figure 20)",
                directory / "deceleration.png",
            )
        )
    return written
