"""Recompute the paper's Tables 1–4 with the core, next to the printed values."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TypedDict

import numpy as np

from fracpd_ros.core import (
    GAIN_SYMBOLS,
    PAPER_FRICTION_KF,
    PAPER_MEMORY,
    PAPER_SAMPLE_TIME_S,
    PAPER_TRAJECTORY,
    ControllerConfig,
    Gains,
    Law,
    RotorParameters,
    SimulationResult,
    TrapezoidalProfile,
    Tuning,
    natural_frequency,
    simulate_continuous,
    simulate_discrete,
    step_metrics,
    tracking_metrics,
)
from fracpd_ros.paper import reference as ref

Table = dict[str, dict[str, float]]


class GainTable(TypedDict):
    """Table 3 in the ``--json`` schema."""

    omega_n: float
    pd: dict[str, float]
    pdd_half: dict[str, float]
    pd_mu: dict[str, float]


class Tables(TypedDict):
    """All four tables in the ``fracpd-paper --json`` schema."""

    table1: Table
    table2: Table
    table3: GainTable
    table4: dict[str, Table]


STEP_KEYS = ("settling_energy", "settling_time", "rise_time", "overshoot_pct")

DTS_DELAY_SAMPLES = 0
"""The DTS applies each command in the period it was computed for (no extra delay)."""


@dataclass(frozen=True)
class Reproduction:
    """Computed tables in the ``fracpd-paper --json`` schema, and the paper's values.

    ``computed`` and ``printed`` have the same keys; ``printed`` lacks what the
    paper does not print (the overshoot of each row is printed once, 13.5 %).
    """

    computed: Tables
    printed: Tables


def _step_rows(tunings: dict[str, Tuning], names: tuple[str, str]) -> Table:
    rows: Table = {}
    for key, tuning in tunings.items():
        m = step_metrics(tuning)
        params = {name: getattr(tuning, name) for name in names}
        rows[key] = params | {k: getattr(m, k) for k in STEP_KEYS}
    return rows


def table1() -> Table:
    """Step indexes of the PD^μ sets a′…e′ (exact CTS)."""
    tunings = {k: Tuning.pd_mu(mu=v[0], phi=v[1]) for k, v in ref.TABLE1.items()}
    return _step_rows(tunings, ("mu", "phi"))


def table2() -> Table:
    """Step indexes of the PDD^{1/2} sets a″…e″ (exact CTS)."""
    tunings = {k: Tuning.pdd_half(zeta=v[0], psi=v[1]) for k, v in ref.TABLE2.items()}
    return _step_rows(tunings, ("zeta", "psi"))


def trajectory_gains(inertia_kgm2: float = ref.TUNING_INERTIA_KGM2) -> dict[str, Gains]:
    """Dimensional gains of the three Section-7 laws for K_p = 0.25 N·m/rad (Eqs. 11–13)."""
    return {
        law: tuning.gains(ref.KP_NM_PER_RAD, inertia_kgm2)
        for law, tuning in ref.TRAJECTORY_TUNINGS.items()
    }


def gain_row(gains: Gains) -> dict[str, float]:
    """One row of Table 3: K_p and the law's own gains under the paper's symbols."""
    return {GAIN_SYMBOLS[name]: value for name, value in gains.own().items()}


def table3(inertia_kgm2: float = ref.TUNING_INERTIA_KGM2) -> GainTable:
    """Table 3 recomputed from the dimensionless sets, K_p and J."""
    gains = trajectory_gains(inertia_kgm2)
    return GainTable(
        omega_n=natural_frequency(ref.KP_NM_PER_RAD, inertia_kgm2),
        pd=gain_row(gains["pd"]),
        pdd_half=gain_row(gains["pdd_half"]),
        pd_mu=gain_row(gains["pd_mu"]),
    )


def paper_trajectory() -> TrapezoidalProfile:
    """α = 0.2, t_fin = 1 s, θ_r = 80 rad (:data:`~fracpd_ros.core.PAPER_TRAJECTORY`)."""
    return PAPER_TRAJECTORY


def paper_dts_config(gains: Gains) -> ControllerConfig:
    """The discrete controller of Section 7: Ts = 6 ms, n = 6, K_f compensation."""
    return ControllerConfig(
        gains,
        sample_time_s=PAPER_SAMPLE_TIME_S,
        memory=PAPER_MEMORY,
        friction_kf=PAPER_FRICTION_KF,
    )


def trajectory_runs() -> dict[str, dict[str, SimulationResult]]:
    """CTS and DTS runs of the three laws on the paper's trapezoid, sampled at Ts."""
    rotor = RotorParameters()
    profile = paper_trajectory()
    time_s = np.arange(round(ref.RUN_DURATION_S / PAPER_SAMPLE_TIME_S) + 1) * PAPER_SAMPLE_TIME_S
    runs: dict[str, dict[str, SimulationResult]] = {"CTS": {}, "DTS": {}}
    for law, gains in trajectory_gains().items():
        runs["CTS"][law] = simulate_continuous(gains, profile, time_s, rotor)
        runs["DTS"][law] = simulate_discrete(
            paper_dts_config(gains),
            profile,
            ref.RUN_DURATION_S,
            rotor,
            delay_samples=DTS_DELAY_SAMPLES,
        )
    return runs


def table4(runs: dict[str, dict[str, SimulationResult]] | None = None) -> dict[str, Table]:
    """Table 4 metrics of the CTS and DTS runs."""
    runs = runs or trajectory_runs()
    return {
        model: {law: tracking_metrics(result).as_dict() for law, result in by_law.items()}
        for model, by_law in runs.items()
    }


def printed_tables() -> Tables:
    """The paper's values in the JSON schema."""
    step_names = ("settling_energy", "settling_time", "rise_time")
    t1 = {
        k: {"mu": v[0], "phi": v[1]}
        | dict(zip(step_names, v[2:], strict=True))
        | {"overshoot_pct": ref.OVERSHOOT_PCT}
        for k, v in ref.TABLE1.items()
    }
    t2 = {
        k: {"zeta": v[0], "psi": v[1]}
        | dict(zip(step_names, v[2:], strict=True))
        | {"overshoot_pct": ref.OVERSHOOT_PCT}
        for k, v in ref.TABLE2.items()
    }
    t4 = {
        model: {
            law: dict(zip(ref.TABLE4_KEYS, values, strict=True)) for law, values in by_law.items()
        }
        for model, by_law in ref.TABLE4.items()
        if model != "ET"
    }
    t3 = GainTable(
        omega_n=ref.OMEGA_N_RAD_S,
        pd=gain_row(ref.TABLE3_GAINS[Law.PD]),
        pdd_half=gain_row(ref.TABLE3_GAINS[Law.PDD_HALF]),
        pd_mu=gain_row(ref.TABLE3_GAINS[Law.PD_MU]),
    )
    return Tables(table1=t1, table2=t2, table3=t3, table4=t4)


def reproduce(runs: dict[str, dict[str, SimulationResult]] | None = None) -> Reproduction:
    """All four tables, computed and printed."""
    computed = Tables(table1=table1(), table2=table2(), table3=table3(), table4=table4(runs))
    return Reproduction(computed=computed, printed=printed_tables())


def deviation_pct(computed: float, printed: float) -> float:
    """(computed − printed)/printed in %, NaN where the printed value is 0."""
    return float("nan") if printed == 0 else 100.0 * (computed - printed) / printed


def reduction_pct(by_law: Table, law: str) -> float:
    """Change of e_max of ``law`` against PD in % (Section 7: −55 % for PDD^{1/2} in DTS)."""
    return 100.0 * (by_law[law]["e_max"] / by_law["pd"]["e_max"] - 1.0)


ENERGY_CHECK_STEP_S = 1e-4


def energy_integral(law: str) -> float:
    """∫ M*_r² dt over the Table-4 run of ``law`` (CTS), in N²·m²·s, by a fine trapezoid rule.

    Table 4's E_s of 22 "N²m²s" is this integral (about 0.13 N²·m²·s) divided by
    Ts = 6 ms, i.e. the plain sum of the squared torque samples.
    """
    gains = trajectory_gains()[law]
    steps = round(ref.RUN_DURATION_S / ENERGY_CHECK_STEP_S)
    time_s = np.arange(steps + 1, dtype=np.float64) * ENERGY_CHECK_STEP_S
    result = simulate_continuous(gains, paper_trajectory(), time_s, RotorParameters())
    squared = result.command**2
    # The trapezoid rule by hand: numpy 1.26 (Ubuntu 24.04's) has no np.trapezoid.
    return float(np.sum((squared[1:] + squared[:-1]) * np.diff(time_s)) / 2.0)
