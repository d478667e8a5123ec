"""Figures 9–13, 16 and 17 of the paper, drawn from the core's simulations."""

from __future__ import annotations

import matplotlib as mpl

mpl.use("Agg")

from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np

from fracpd_ros.core import (
    FractionalLoop,
    Law,
    SimulationResult,
    TrapezoidalProfile,
    Tuning,
    continuous_response,
    step_response,
)
from fracpd_ros.paper import reference as ref

if TYPE_CHECKING:
    from pathlib import Path

    from matplotlib.figure import Figure

SET_COLOURS = ("tab:purple", "tab:orange", "black", "tab:cyan", "tab:olive")
DIMENSIONLESS_DURATIONS = {11: 5.0, 12: 10.0, 13: 20.0}


def _save(fig: Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _step_figure(number: int, sets: dict[str, Tuning], label: str, path: Path) -> Path:
    t = np.linspace(0.0, 12.0, 1201)
    fig, ax = plt.subplots(figsize=(7, 4))
    for colour, (key, tuning) in zip(SET_COLOURS, sets.items(), strict=True):
        theta, _ = step_response(tuning, t)
        ax.plot(t, theta, color=colour, label=f"{key}: {label.format(t=tuning)}")
    ax.axhline(1.0, color="black", lw=0.6)
    ax.set_xlabel(r"dimensionless time $t_{ad} = \omega_n t$ [-]")
    ax.set_ylabel(r"$\theta_{ad}$ [-]")
    ax.set_title(f"Figure {number}: step response, equal overshoot (13.5 %)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def _trapezoid_figure(number: int, duration_ad: float, path: Path) -> Path:
    profile = TrapezoidalProfile(
        alpha=ref.TRAJECTORY_ALPHA, duration_s=duration_ad, displacement_rad=1.0
    )
    t = np.linspace(0.0, 1.5 * duration_ad, 1501)
    fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    axes[0].plot(t, profile.sample(t).position, color="black", label="set-point")
    for law, tuning in ref.TRAJECTORY_TUNINGS.items():
        loop = FractionalLoop(tuning.derivative_terms())
        error, _, torque = continuous_response(loop, profile.onsets(), t)
        colour = law.info.colour
        axes[0].plot(t, profile.sample(t).position - error, color=colour, label=law.info.tex)
        axes[1].plot(t, error, color=colour)
        axes[2].plot(t, torque, color=colour)
    for ax, ylabel in zip(
        axes, (r"$\theta_{ad}$ [-]", r"$e_{\theta,ad}$ [-]", r"$M_{ad}$ [-]"), strict=True
    ):
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[2].set_xlabel(r"dimensionless time $t_{ad}$ [-]")
    axes[0].set_title(
        rf"Figure {number}: trapezoid, $\alpha$ = 0.2, $t_{{ad,fin}}$ = {duration_ad:g}"
    )
    return _save(fig, path)


def _dimensional_figure(
    number: int, model: str, runs: dict[str, SimulationResult], path: Path
) -> Path:
    fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    first = next(iter(runs.values()))
    axes[0].plot(first.time_s, first.reference, color="black", label="set-point")
    for law, result in runs.items():
        colour = Law(law).info.colour
        axes[0].plot(result.time_s, result.position, color=colour, label=Law(law).info.tex)
        axes[1].plot(result.time_s, result.error, color=colour)
        axes[2].plot(result.time_s, result.command, color=colour)
    for ax, ylabel in zip(
        axes, (r"$\theta$ [rad]", r"$e_\theta$ [rad]", r"$M^*_r$ [N m]"), strict=True
    ):
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[2].set_xlabel("time t [s]")
    axes[0].set_title(rf"Figure {number}: {model}, $\alpha$ = 0.2, $t_{{fin}}$ = 1 s")
    return _save(fig, path)


def write_figures(directory: Path, runs: dict[str, dict[str, SimulationResult]]) -> list[Path]:
    """Write every figure into ``directory`` (created if missing); return the paths."""
    directory.mkdir(parents=True, exist_ok=True)
    table1 = {k: Tuning.pd_mu(mu=v[0], phi=v[1]) for k, v in ref.TABLE1.items()}
    table2 = {k: Tuning.pdd_half(zeta=v[0], psi=v[1]) for k, v in ref.TABLE2.items()}
    written = [
        _step_figure(
            9, table1, r"$\mu$={t.mu:g}, $\varphi$={t.phi:g}", directory / "fig09_step_pd_mu.png"
        ),
        _step_figure(
            10,
            table2,
            r"$\zeta$={t.zeta:g}, $\psi$={t.psi:g}",
            directory / "fig10_step_pdd_half.png",
        ),
    ]
    for number, duration in DIMENSIONLESS_DURATIONS.items():
        written.append(
            _trapezoid_figure(
                number, duration, directory / f"fig{number}_trapezoid_tad{duration:g}.png"
            )
        )
    written.append(_dimensional_figure(16, "CTS", runs["CTS"], directory / "fig16_cts.png"))
    written.append(_dimensional_figure(17, "DTS", runs["DTS"], directory / "fig17_dts.png"))
    return written
