"""Control laws, their gains, and the dimensionless tuning of Eqs. 11–13."""

from __future__ import annotations

import math
from dataclasses import dataclass

from fracpd_ros.core import checks
from fracpd_ros.core.errors import CoreError
from fracpd_ros.core.laws import Law

HALF = 0.5
MU_RANGE = (0.0, 2.0)


@dataclass(frozen=True, slots=True)
class Term:
    """One derivative term ``gain · d^order e / dt^order`` of a control law."""

    gain: float
    order: float


def natural_frequency(kp: float, inertia_kgm2: float) -> float:
    """Undamped closed-loop natural frequency ω_n = (K_p/J)^{1/2} in rad/s (Section 4)."""
    return math.sqrt(checks.positive("kp", kp) / checks.positive("inertia_kgm2", inertia_kgm2))


def _law(value: Law | str) -> Law:
    try:
        return Law(value)
    except ValueError as exc:
        msg = f"law={value!r}: must be one of {', '.join(m.value for m in Law)}"
        raise CoreError(msg) from exc


def _check_unused(params: Gains | Tuning, names: tuple[str, ...], own: tuple[str, ...]) -> None:
    """Reject a parameter among ``names`` that the chosen law does not have (``own``)."""
    for name in names:
        if name not in own and getattr(params, name) != 0.0:
            msg = f"{name}={getattr(params, name)!r}: must be 0 for law {params.law.value}"
            raise CoreError(msg)
    if "mu" not in own and params.mu != 1.0:
        msg = f"mu={params.mu!r}: only law pd_mu has a free order; use 1"
        raise CoreError(msg)


@dataclass(frozen=True, slots=True)
class Gains:
    """Dimensional gains of one law, validated.

    Parameters
    ----------
    law : Law
        Which law (Eq. 6 for ``pd_mu``, Eq. 7 for ``pdd_half``; ``pd`` is Eq. 7
        with K_hd = 0).
    kp : float
        Proportional gain K_p in N·m/rad, > 0.
    kd : float
        Derivative gain K_d in N·m·s/rad, >= 0 (``pd``, ``pdd_half``).
    khd : float
        Half-derivative gain K_hd in N·m·s^{1/2}/rad, >= 0 (``pdd_half``).
    kfd : float
        Fractional-derivative gain K_fd in N·m·s^μ/rad, >= 0 (``pd_mu``).
    mu : float
        Fractional order μ in [0, 2] (``pd_mu``; 1 otherwise).

    """

    law: Law
    kp: float
    kd: float = 0.0
    khd: float = 0.0
    kfd: float = 0.0
    mu: float = 1.0

    def __post_init__(self) -> None:
        """Check each gain and that only the law's own gains are set."""
        object.__setattr__(self, "law", _law(self.law))
        checks.positive("kp", self.kp)
        for name in ("kd", "khd", "kfd"):
            checks.non_negative(name, getattr(self, name))
        checks.in_range("mu", self.mu, *MU_RANGE)
        _check_unused(self, ("kd", "khd", "kfd"), self.law.info.gains)

    @classmethod
    def pd(cls, kp: float, kd: float) -> Gains:
        """PD: M = K_p e + K_d ė."""
        return cls(Law.PD, kp, kd=kd)

    @classmethod
    def pd_mu(cls, kp: float, kfd: float, mu: float) -> Gains:
        """PD^μ: M = K_p e + K_fd D^μ e (Eq. 6)."""
        return cls(Law.PD_MU, kp, kfd=kfd, mu=mu)

    @classmethod
    def pdd_half(cls, kp: float, kd: float, khd: float) -> Gains:
        """PDD^{1/2}: M = K_p e + K_d ė + K_hd D^{1/2} e (Eq. 7)."""
        return cls(Law.PDD_HALF, kp, kd=kd, khd=khd)

    def own(self) -> dict[str, float]:
        """K_p and the law's own gains by name (``kp`` and :attr:`LawInfo.gains`)."""
        return {name: float(getattr(self, name)) for name in ("kp", *self.law.info.gains)}

    def derivative_terms(self) -> tuple[Term, ...]:
        """The terms beyond K_p e, as (gain, order) pairs (Eqs. 9–10)."""
        if self.law is Law.PD:
            return (Term(self.kd, 1.0),)
        if self.law is Law.PD_MU:
            return (Term(self.kfd, self.mu),)
        return (Term(self.kd, 1.0), Term(self.khd, HALF))

    def tuning(self, inertia_kgm2: float) -> Tuning:
        """Dimensionless form for a rotor of inertia J in kg·m² (Eqs. 11–13)."""
        inertia = checks.positive("inertia_kgm2", inertia_kgm2)
        root = math.sqrt(self.kp * inertia)
        if self.law is Law.PD:
            return Tuning.pd(zeta=self.kd / (2.0 * root))
        if self.law is Law.PD_MU:
            phi = self.kfd / (self.kp ** (1.0 - self.mu / 2.0) * inertia ** (self.mu / 2.0))
            return Tuning.pd_mu(mu=self.mu, phi=phi)
        psi = self.khd / (self.kp**0.75 * inertia**0.25)
        return Tuning.pdd_half(zeta=self.kd / (2.0 * root), psi=psi)


@dataclass(frozen=True, slots=True)
class Tuning:
    """Dimensionless parameters of one law (Eqs. 11–13), validated.

    Parameters
    ----------
    law : Law
        Which law.
    zeta : float
        ζ = K_d/(2 (K_p J)^{1/2}) (Eq. 12), >= 0 (``pd``, ``pdd_half``).
    psi : float
        ψ = K_hd/(K_p^{3/4} J^{1/4}) (Eq. 13), >= 0 (``pdd_half``).
    phi : float
        φ = K_fd/(K_p^{1-μ/2} J^{μ/2}) (Eq. 11), >= 0 (``pd_mu``).
    mu : float
        Fractional order μ in [0, 2] (``pd_mu``; 1 otherwise).

    """

    law: Law
    zeta: float = 0.0
    psi: float = 0.0
    phi: float = 0.0
    mu: float = 1.0

    def __post_init__(self) -> None:
        """Check each parameter and that only the law's own are set."""
        object.__setattr__(self, "law", _law(self.law))
        for name in ("zeta", "psi", "phi"):
            checks.non_negative(name, getattr(self, name))
        checks.in_range("mu", self.mu, *MU_RANGE)
        _check_unused(self, ("zeta", "psi", "phi"), self.law.info.dimensionless)

    @classmethod
    def pd(cls, zeta: float) -> Tuning:
        """PD with damping ratio ζ."""
        return cls(Law.PD, zeta=zeta)

    @classmethod
    def pd_mu(cls, mu: float, phi: float) -> Tuning:
        """PD^μ with order μ and φ (Eq. 16)."""
        return cls(Law.PD_MU, phi=phi, mu=mu)

    @classmethod
    def pdd_half(cls, zeta: float, psi: float) -> Tuning:
        """PDD^{1/2} with ζ and ψ (Eq. 17)."""
        return cls(Law.PDD_HALF, zeta=zeta, psi=psi)

    def derivative_terms(self) -> tuple[Term, ...]:
        """Dimensionless controller G_c,ad(s) = 1 + Σ gain·s^order (Eqs. 16–17)."""
        if self.law is Law.PD:
            return (Term(2.0 * self.zeta, 1.0),)
        if self.law is Law.PD_MU:
            return (Term(self.phi, self.mu),)
        return (Term(2.0 * self.zeta, 1.0), Term(self.psi, HALF))

    def gains(self, kp: float, inertia_kgm2: float) -> Gains:
        """Dimensional gains for K_p in N·m/rad and J in kg·m² (Eqs. 11–13 inverted)."""
        kp = checks.positive("kp", kp)
        inertia = checks.positive("inertia_kgm2", inertia_kgm2)
        root = math.sqrt(kp * inertia)
        if self.law is Law.PD:
            return Gains.pd(kp, kd=2.0 * self.zeta * root)
        if self.law is Law.PD_MU:
            kfd = self.phi * kp ** (1.0 - self.mu / 2.0) * inertia ** (self.mu / 2.0)
            return Gains.pd_mu(kp, kfd=kfd, mu=self.mu)
        return Gains.pdd_half(
            kp, kd=2.0 * self.zeta * root, khd=self.psi * kp**0.75 * inertia**0.25
        )
