"""The paper's experimental set-up (Section 7) as typed values, the defaults of the package.

The bench (a 1.04e-3 kg·m² rotor on a 3.4 N·m motor, viscous friction
compensated), the discrete implementation (Ts = 6 ms, a 6-weight GL filter),
Table 3's gains with the dimensionless sets of Section 6 behind them, and the
trapezoid they were compared on. The printed results (Tables 1, 2 and 4) are in
:mod:`fracpd_ros.paper.reference`.
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Final

from fracpd_ros.core.gains import Gains, Tuning
from fracpd_ros.core.laws import Law
from fracpd_ros.core.setpoints import TrapezoidalProfile

PAPER_SAMPLE_TIME_S: Final = 0.006
"""Ts of the bench's controller, s."""
PAPER_MEMORY: Final = 6
"""GL filter weights n ("6th order digital filters")."""
PAPER_INERTIA_KGM2: Final = 1.04e-3
"""J of the bench rotor (motor rotor, joint, shaft, flywheel), kg·m²."""
PAPER_FRICTION_KF: Final = 1.45e-3
"""Viscous friction K_f measured on the bench and compensated, N·m·s/rad."""
PAPER_TORQUE_LIMIT_NM: Final = 3.4
"""Maximum continuous torque of the Kollmorgen AKM42G, N·m."""

PAPER_KP: Final = 0.25
"""K_p of Section 7, N·m/rad."""
PAPER_OMEGA_N_RAD_S: Final = 15.453
"""ω_n printed in Section 7, rad/s."""
TUNING_INERTIA_KGM2: Final = PAPER_KP / PAPER_OMEGA_N_RAD_S**2
"""J = K_p/ω_n² ≈ 1.0469e-3 kg·m²: the inertia that reproduces Table 3 (the bench's 1.04e-3
gives ω_n = 15.504 rad/s and K_d 0.34 % lower)."""

TABLE3_GAINS: Final = MappingProxyType(
    {
        Law.PD: Gains.pd(kp=PAPER_KP, kd=3.236e-2),
        Law.PDD_HALF: Gains.pdd_half(kp=PAPER_KP, kd=3.527e-2, khd=0.127),
        Law.PD_MU: Gains.pd_mu(kp=PAPER_KP, kfd=0.105, mu=0.8),
    }
)
"""Table 3: the dimensional gains of the bench."""

TRAJECTORY_TUNINGS: Final = MappingProxyType(
    {
        Law.PD: Tuning.pd(zeta=1.0),
        Law.PD_MU: Tuning.pd_mu(mu=0.8, phi=3.75),
        Law.PDD_HALF: Tuning.pdd_half(zeta=1.09, psi=2.0),
    }
)
"""The sets behind Table 3 (Sections 6–7): c′/a″ (PD_1.0), a′ (PD^μ), e″ (PDD^{1/2})."""

PAPER_TRAJECTORY: Final = TrapezoidalProfile(alpha=0.2, duration_s=1.0, displacement_rad=80.0)
"""The trapezoid of Section 7: α = 0.2, t_fin = 1 s, θ_r = 80 rad, from rest at 0."""
PAPER_SETTLE_S: Final = 0.5
"""Run time after t_fin in Table 4, s: the torque dies out in it."""
