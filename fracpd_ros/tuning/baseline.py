"""Table 4's DTS rows next to a PD tuned to each fractional law's effective stiffness.

At Ts = 6 ms and n = 6 the truncated GL filter adds K_frac·Σ w_j/Ts^α to the
static stiffness (:func:`~fracpd_ros.tuning.frequency.added_stiffness`), which
more than doubles it for the paper's PD^μ and PDD^{1/2}. A PD with
K_p = that effective stiffness and ζ = 1 (the paper's PD_1.0 criterion, on the
tuning inertia of Table 3) is the fair baseline to compare them with.
"""

from __future__ import annotations

from dataclasses import dataclass

from fracpd_ros.core import (
    Gains,
    RotorParameters,
    TrackingMetrics,
    simulate_discrete,
    tracking_metrics,
)
from fracpd_ros.paper import reference as ref
from fracpd_ros.paper.tables import paper_dts_config, paper_trajectory, trajectory_gains
from fracpd_ros.tuning.frequency import effective_stiffness, fair_pd


@dataclass(frozen=True)
class DtsRow:
    """One DTS run of the paper's Section-7 setup.

    Attributes
    ----------
    label : str
        ``pd``, ``pd_mu``, ``pdd_half``, or ``fair_pd_for_<law>``.
    gains : Gains
        The law and its gains.
    effective_stiffness : float
        K_p plus the GL filter's static stiffness, N·m/rad.
    metrics : TrackingMetrics
        e_max, e_mean (rad), M*_max (N·m), E_s (N²m²s, Table 4's units).
    printed : tuple of float or None
        Table 4's DTS row (e_max, e_mean, M*_max, E_s), None for a fair PD.

    """

    label: str
    gains: Gains
    effective_stiffness: float
    metrics: TrackingMetrics
    printed: tuple[float, float, float, float] | None


def _run(gains: Gains) -> tuple[float, TrackingMetrics]:
    config = paper_dts_config(gains)
    result = simulate_discrete(config, paper_trajectory(), ref.RUN_DURATION_S, RotorParameters())
    return effective_stiffness(config), tracking_metrics(result)


def dts_rows(zeta: float = 1.0) -> list[DtsRow]:
    """The three laws of Table 4 (DTS) and, after each fractional law, its fair PD."""
    rows = []
    for law, gains in trajectory_gains().items():
        stiffness, metrics = _run(gains)
        rows.append(DtsRow(law, gains, stiffness, metrics, ref.TABLE4["DTS"][law]))
        if law != "pd":
            baseline = fair_pd(paper_dts_config(gains), ref.TUNING_INERTIA_KGM2, zeta)
            rows.append(DtsRow(f"fair_pd_for_{law}", baseline, *_run(baseline), None))
    return rows
