"""The values printed in the paper (Bruzzone, Fanghella, Baggetta 2020), Tables 1–4."""

from __future__ import annotations

from typing import Final

from fracpd_ros.core import Tuning

KP_NM_PER_RAD: Final = 0.25
"""K_p of Section 7."""
OMEGA_N_RAD_S: Final = 15.453
"""ω_n printed in Section 7."""
TUNING_INERTIA_KGM2: Final = KP_NM_PER_RAD / OMEGA_N_RAD_S**2
"""J = K_p/ω_n² ≈ 1.0469e-3 kg·m²: the inertia that reproduces Table 3 (the bench's 1.04e-3
gives ω_n = 15.504 rad/s and K_d 0.34 % lower)."""

TRAJECTORY_ALPHA: Final = 0.2
TRAJECTORY_DURATION_S: Final = 1.0
TRAJECTORY_DISPLACEMENT_RAD: Final = 80.0
RUN_DURATION_S: Final = 1.5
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

# Table 3: dimensional gains (ω_n is OMEGA_N_RAD_S).
TABLE3_GAINS: Final = {
    "pd": {"Kp": 0.25, "Kd": 3.236e-2},
    "pdd_half": {"Kp": 0.25, "Kd": 3.527e-2, "Khd": 0.127},
    "pd_mu": {"Kp": 0.25, "Kfd": 0.105, "mu": 0.8},
}

# The three laws compared in Sections 6–7: c′/a″ (PD_1.0), a′ (PD^μ), e″ (PDD^{1/2}).
TRAJECTORY_TUNINGS: Final = {
    "pd": Tuning.pd(zeta=1.0),
    "pd_mu": Tuning.pd_mu(mu=0.8, phi=3.75),
    "pdd_half": Tuning.pdd_half(zeta=1.09, psi=2.0),
}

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
TABLE4_KEYS: Final = ("e_max", "e_mean", "m_max", "e_s")
LAWS: Final = ("pd", "pd_mu", "pdd_half")
