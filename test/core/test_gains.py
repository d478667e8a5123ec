import math

import pytest
from numpy.testing import assert_allclose

from fracpd_ros.core import CoreError, Gains, Law, Term, Tuning, natural_frequency

J_TABLE3 = 0.25 / 15.453**2


def test_natural_frequency_of_section7() -> None:
    assert natural_frequency(0.25, J_TABLE3) == pytest.approx(15.453)
    assert natural_frequency(0.25, 1.04e-3) == pytest.approx(15.5043, rel=1e-5)


@pytest.mark.parametrize(
    "tuning",
    [Tuning.pd(1.0), Tuning.pd_mu(0.8, 3.75), Tuning.pdd_half(1.09, 2.0), Tuning.pd_mu(1.3, 0.5)],
)
def test_dimensional_and_dimensionless_forms_round_trip(tuning: Tuning) -> None:
    back = tuning.gains(0.25, 1.04e-3).tuning(1.04e-3)
    assert back.law is tuning.law
    assert_allclose(
        [back.zeta, back.psi, back.phi, back.mu],
        [tuning.zeta, tuning.psi, tuning.phi, tuning.mu],
        rtol=1e-12,
    )


def test_equations_11_to_13_give_table3() -> None:
    pd = Tuning.pd(1.0).gains(0.25, J_TABLE3)
    pdd = Tuning.pdd_half(1.09, 2.0).gains(0.25, J_TABLE3)
    pdmu = Tuning.pd_mu(0.8, 3.75).gains(0.25, J_TABLE3)
    assert_allclose(pd.kd, 3.236e-2, rtol=5e-3)
    assert_allclose(pdd.kd, 3.527e-2, rtol=5e-3)
    assert_allclose(pdd.khd, 0.127, rtol=5e-3)
    assert_allclose(pdmu.kfd, 0.105, rtol=5e-3)


def test_pd_mu_with_mu_1_is_pd_with_zeta_phi_over_2() -> None:
    # Section 4: μ = 1 makes PD^μ a PD with ζ = φ/2.
    a = Tuning.pd_mu(1.0, 2.4).gains(0.25, 1e-3)
    b = Tuning.pd(1.2).gains(0.25, 1e-3)
    assert a.kfd == pytest.approx(b.kd)


def test_derivative_terms_are_the_transfer_functions_of_eqs_9_10_16_17() -> None:
    assert Gains.pdd_half(0.25, 0.03, 0.12).derivative_terms() == (Term(0.03, 1.0), Term(0.12, 0.5))
    assert Gains.pd_mu(0.25, 0.1, 0.8).derivative_terms() == (Term(0.1, 0.8),)
    assert Tuning.pdd_half(1.09, 2.0).derivative_terms() == (Term(2.18, 1.0), Term(2.0, 0.5))
    assert Tuning.pd(1.0).derivative_terms() == (Term(2.0, 1.0),)


@pytest.mark.parametrize(
    ("build", "pattern"),
    [
        (lambda: Gains.pd(0.0, 0.1), r"kp=0\.0: must be in \(0, inf\)"),
        (lambda: Gains.pd(0.25, math.nan), r"kd=nan: must be a finite"),
        (lambda: Gains.pdd_half(0.25, 0.1, -1.0), r"khd=-1\.0: must be in \[0, inf\)"),
        (lambda: Gains.pd_mu(0.25, 0.1, 2.5), r"mu=2\.5: must be in \[0, 2\]"),
        (lambda: Gains(Law.PD, 0.25, kd=0.1, khd=0.2), r"khd=0\.2: must be 0 for law pd"),
        (lambda: Gains(Law.PD, 0.25, kd=0.1, mu=0.5), r"mu=0\.5: only law pd_mu"),
        (lambda: Gains("pid", 0.25), r"law='pid': must be one of pd, pd_mu, pdd_half"),  # type: ignore[arg-type]
        (lambda: Tuning.pdd_half(-1.0, 0.5), r"zeta=-1\.0: must be in \[0, inf\)"),
        (
            lambda: Tuning(Law.PD_MU, zeta=1.0, phi=1.0, mu=0.9),
            r"zeta=1\.0: must be 0 for law pd_mu",
        ),
        (lambda: Tuning.pd(1.0).gains(0.25, 0.0), r"inertia_kgm2=0\.0: must be in \(0, inf\)"),
        (lambda: natural_frequency(-1.0, 1e-3), r"kp=-1\.0: must be in \(0, inf\)"),
    ],
)
def test_bad_gains_are_errors_that_name_the_value(build: object, pattern: str) -> None:
    with pytest.raises(CoreError, match=pattern):
        build()  # type: ignore[operator]
