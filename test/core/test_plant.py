import math

import pytest
from numpy.testing import assert_allclose

from fracpd_ros.core import CoreError, RotorParameters, RotorPlant, RotorState, zoh_coefficients


def test_constant_torque_matches_the_analytic_solution_with_friction() -> None:
    rotor = RotorParameters(inertia_kgm2=1.04e-3, viscous_friction=1.45e-3)
    plant = RotorPlant(rotor, 0.006)
    torque, a = 0.1, 1.45e-3 / 1.04e-3
    for _ in range(100):
        state = plant.step(torque)
    t = 0.6
    omega = torque / 1.45e-3 * (1 - math.exp(-a * t))
    theta = torque / 1.45e-3 * (t - (1 - math.exp(-a * t)) / a)
    assert_allclose(state, (theta, omega), rtol=1e-12)


def test_frictionless_rotor_is_a_double_integrator() -> None:
    plant = RotorPlant(RotorParameters(viscous_friction=0.0), 0.01, RotorState(1.0, 2.0))
    state = plant.step(0.5)
    assert_allclose(
        state, (1.0 + 2.0 * 0.01 + 0.5 * 0.01**2 / (2 * 1.04e-3), 2.0 + 0.5 * 0.01 / 1.04e-3)
    )


def test_two_half_steps_equal_one_step() -> None:
    rotor = RotorParameters()
    a = RotorPlant(rotor, 0.003, RotorState(0.2, -1.0))
    b = RotorPlant(rotor, 0.006, RotorState(0.2, -1.0))
    a.step(0.3)
    assert_allclose(a.step(0.3), b.step(0.3), rtol=1e-12)


def test_series_branch_is_continuous_with_the_exact_one() -> None:
    tiny = zoh_coefficients(RotorParameters(viscous_friction=1e-13), 0.006)
    small = zoh_coefficients(RotorParameters(viscous_friction=1e-9), 0.006)
    assert_allclose(tiny, small, rtol=1e-6)


def test_bad_plant_arguments() -> None:
    with pytest.raises(CoreError, match=r"inertia_kgm2=0\.0: must be in \(0, inf\)"):
        RotorParameters(inertia_kgm2=0.0)
    with pytest.raises(CoreError, match=r"viscous_friction=-1\.0"):
        RotorParameters(viscous_friction=-1.0)
    plant = RotorPlant(RotorParameters(), 0.006)
    with pytest.raises(CoreError, match=r"torque_nm=nan"):
        plant.step(math.nan)
    assert plant.state == RotorState(0.0, 0.0)
