"""The values printed in the paper (Bruzzone, Fanghella, Baggetta 2020), Tables 1–4.

The set-up they were obtained with (Table 3's gains, the trapezoid, the bench)
is the core's :mod:`fracpd_ros.core.paper_setup`, re-exported here.
"""

from __future__ import annotations

from typing import Final

from fracpd_ros.core import (
    PAPER_KP,
    PAPER_OMEGA_N_RAD_S,
    PAPER_SETTLE_S,
    PAPER_TRAJECTORY,
    TABLE3_GAINS,
    TRACKING_COLUMNS,
    TRAJECTORY_TUNINGS,
    TUNING_INERTIA_KGM2,
    Law,
)

KP_NM_PER_RAD: Final = PAPER_KP
"""K_p of Section 7."""
OMEGA_N_RAD_S: Final = PAPER_OMEGA_N_RAD_S
"""ω_n printed in Section 7."""

TRAJECTORY_ALPHA: Final = PAPER_TRAJECTORY.alpha
TRAJECTORY_DURATION_S: Final = PAPER_TRAJECTORY.duration_s
TRAJECTORY_DISPLACEMENT_RAD: Final = PAPER_TRAJECTORY.displacement_rad
RUN_DURATION_S: Final = PAPER_TRAJECTORY.duration_s + PAPER_SETTLE_S
"""Simulated time for Table 4: the motion plus 0.5 s in which the torque dies out."""

# Table 1: (μ, φ) → E_s,ad, settling time, rise time (dimensionless); overshoot 13.5 %.
TABLE1: Final = {
    "a1": (0.8, 3.75, 17.84, 3.46, 0.46),
    "b1": (0.9, 2.46, 5.28, 4.78, 0.62),
    "c1": (1.0, 2.0, 3.14, 5.41, 0.73),
    "d1": (1.1, 1.82, 22.60, 5.87, 0.84),
    "e1": (1.2, 1.76, 137.28, 6.28, 0.95),
}
# Table 2: (ζ, ψ) → E_s,ad, settling time, rise time.
TABLE2: Final = {
    "a2": (1.0, 0.0, 3.14, 5.41, 0.73),
    "b2": (1.0, 0.5, 3.36, 4.66, 0.63),
    "c2": (1.02, 1.0, 4.08, 4.07, 0.57),
    "d2": (1.05, 1.5, 5.25, 3.58, 0.51),
    "e2": (1.09, 2.0, 6.83, 3.19, 0.46),
}
OVERSHOOT_PCT: Final = 13.5

# Table 4: e_max [rad], e_mean [rad], M*_max [N·m], E_s [N²m²s].
TABLE4: Final = {
    "CTS": {
        "pd": (1.679, 0.624, 0.704, 22.016),
        "pdd_half": (0.897, 0.346, 0.671, 21.699),
        "pd_mu": (0.997, 0.386, 0.670, 21.631),
    },
    "DTS": {
        "pd": (1.769, 0.632, 0.710, 23.774),
        "pdd_half": (0.789, 0.279, 0.699, 24.201),
        "pd_mu": (0.832, 0.294, 0.715, 24.508),
    },
    "ET": {
        "pd": (1.732, 0.626, 0.627, 18.217),
        "pdd_half": (0.741, 0.296, 0.616, 18.319),
        "pd_mu": (0.782, 0.313, 0.635, 18.477),
    },
}
TABLE4_KEYS: Final = tuple(TRACKING_COLUMNS)
"""The order of each Table 4 row above: e_max, e_mean, M*_max, E_s."""
LAWS: Final = tuple(Law)
"""The laws in the order of the package's reports (PD, PD^μ, PDD^{1/2})."""

__all__ = [
    "KP_NM_PER_RAD",
    "LAWS",
    "OMEGA_N_RAD_S",
    "OVERSHOOT_PCT",
    "RUN_DURATION_S",
    "TABLE1",
    "TABLE2",
    "TABLE3_GAINS",
    "TABLE4",
    "TABLE4_KEYS",
    "TRAJECTORY_ALPHA",
    "TRAJECTORY_DISPLACEMENT_RAD",
    "TRAJECTORY_DURATION_S",
    "TRAJECTORY_TUNINGS",
    "TUNING_INERTIA_KGM2",
]
