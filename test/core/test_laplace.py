import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fracpd_ros.core import CoreError, FractionalLoop, Term, Tuning, talbot


@pytest.mark.parametrize("a", [0.2, 0.5, 0.8])
def test_talbot_inverts_fractional_powers(a: float) -> None:
    t = np.array([0.1, 1.0, 10.0])
    assert_allclose(
        talbot(lambda s: np.exp(-a * np.log(s)), t), t ** (a - 1) / math.gamma(a), rtol=1e-9
    )


def test_lightly_damped_pd_step_error_over_a_long_horizon() -> None:
    # e(t) = L^-1[s/(s^2 + 2ζs + 1)]: poles near the imaginary axis, where a plain
    # Talbot contour fails at large t; the explicit residues keep it exact.
    zeta = 0.1
    loop = FractionalLoop(Tuning.pd(zeta).derivative_terms())
    t = np.linspace(0.01, 60.0, 500)
    wd = math.sqrt(1 - zeta**2)
    exact = np.exp(-zeta * t) * (np.cos(wd * t) - zeta / wd * np.sin(wd * t))
    assert_allclose(loop.inverse((Term(1.0, 1.0),), t), exact, atol=1e-10)


def test_critically_damped_double_pole() -> None:
    loop = FractionalLoop(Tuning.pd(1.0).derivative_terms())
    t = np.linspace(0.01, 30.0, 300)
    assert_allclose(loop.inverse((Term(1.0, 1.0),), t), (1 - t) * np.exp(-t), atol=1e-10)


def test_principal_sheet_poles_of_pdd_half_match_the_quartic_in_sqrt_s() -> None:
    zeta, psi = 0.3, 0.8
    loop = FractionalLoop(Tuning.pdd_half(zeta, psi).derivative_terms())
    q = np.roots([1.0, 0.0, 2 * zeta, psi, 1.0])  # q = s^(1/2): q^4 + 2ζq^2 + ψq + 1
    principal = np.sort_complex(q[q.real > 0] ** 2)
    assert_allclose(np.sort_complex(loop.poles), principal, rtol=1e-9)
    assert loop.stable


def test_unstable_and_marginal_loops_are_flagged() -> None:
    # Negative damping, s² − 0.5 s + 1: poles 0.25 ± 0.968i, in the right half-plane.
    unstable = FractionalLoop((Term(-0.5, 1.0),))
    assert_allclose(sorted(unstable.poles.real), [0.25, 0.25], rtol=1e-9)
    assert not unstable.stable
    # PD^μ with μ = 2 only adds to the inertia, 1.5 s² + 1: poles on the imaginary axis.
    marginal = FractionalLoop((Term(0.5, 2.0),))
    assert_allclose(np.abs(marginal.poles.imag), math.sqrt(1 / 1.5), rtol=1e-9)
    assert not marginal.stable


def test_impulses_and_zero_time_are_left_out() -> None:
    loop = FractionalLoop(Tuning.pd(1.0).derivative_terms())
    out = loop.inverse((Term(1.0, 2.0),), np.array([-1.0, 0.0]))
    assert_allclose(out, 0.0)


def test_bad_terms() -> None:
    with pytest.raises(CoreError, match="order in"):
        FractionalLoop((Term(1.0, 2.5),))
    loop = FractionalLoop(())
    with pytest.raises(CoreError, match=r"order must be in \[-1, 3\)"):
        loop.inverse((Term(1.0, -2.0),), np.array([1.0]))
