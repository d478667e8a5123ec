import numpy as np
import pytest
from numpy.testing import assert_allclose

from fracpd_ros.core import (
    ControllerConfig,
    CoreError,
    Gains,
    RotorParameters,
    SimulationResult,
    StepSetPoint,
    TrapezoidalProfile,
    Tuning,
    simulate_continuous,
    simulate_discrete,
    step_response,
    tracking_metrics,
)

J = 0.25 / 15.453**2


@pytest.mark.parametrize(
    "tuning", [Tuning.pd(1.0), Tuning.pd_mu(0.8, 3.75), Tuning.pdd_half(1.09, 2.0)]
)
def test_dts_converges_to_the_exact_cts_as_ts_shrinks(tuning: Tuning) -> None:
    # Two independent methods: Laplace inversion vs. full-memory GL time stepping.
    gains = tuning.gains(0.25, J)
    profile = TrapezoidalProfile()
    rotor = RotorParameters()
    ts = 2.5e-4
    dts = simulate_discrete(
        ControllerConfig(gains, sample_time_s=ts, memory=6001, friction_kf=1.45e-3),
        profile,
        1.5,
        rotor,
    )
    cts = simulate_continuous(gains, profile, dts.time_s, rotor)
    assert_allclose(np.max(np.abs(dts.error)), np.max(np.abs(cts.error)), rtol=5e-3)
    assert_allclose(dts.command, cts.command, atol=0.01 * np.max(np.abs(cts.command)))


def test_cts_step_response_of_pd_is_analytic() -> None:
    t = np.linspace(0.01, 10.0, 200)
    theta, torque = step_response(Tuning.pd(1.0), t)
    assert_allclose(theta, 1 - (1 - t) * np.exp(-t), atol=1e-10)
    assert_allclose(torque, (t - 3) * np.exp(-t), atol=1e-9)  # M = e + 2ė, impulse left out


def test_cts_with_friction_compensation_reports_the_command() -> None:
    gains = Gains.pd(0.25, 0.03)
    t = np.linspace(0.0, 1.0, 101)
    r = simulate_continuous(gains, TrapezoidalProfile(), t)
    assert_allclose(r.command - r.control, 1.45e-3 * r.velocity)
    assert_allclose(r.position + r.error, r.reference)


def test_dts_one_sample_delay_shifts_the_applied_command() -> None:
    cfg = ControllerConfig(Gains.pd(0.25, 0.03))
    step = StepSetPoint(1.0)
    direct = simulate_discrete(cfg, step, 0.06)
    delayed = simulate_discrete(cfg, step, 0.06, delay_samples=1)
    assert delayed.position[1] == 0.0
    assert direct.position[1] > 0.0
    assert delayed.command[0] == pytest.approx(direct.command[0])


def test_lockstep_semantics_dts_uses_the_shared_controller_and_plant() -> None:
    cfg = ControllerConfig(Gains.pdd_half(0.25, 0.035, 0.127), friction_kf=1.45e-3)
    r = simulate_discrete(cfg, TrapezoidalProfile(), 1.5)
    assert r.time_s.shape == (251,)
    m = tracking_metrics(r)
    assert m.e_max == pytest.approx(0.782, rel=0.01)


def test_result_shapes_are_checked() -> None:
    z = np.zeros(3)
    with pytest.raises(CoreError, match=r"velocity: shape \(2,\) does not match time_s \(3,\)"):
        SimulationResult(z, z, z, z, np.zeros(2), z, z, z)


def test_bad_simulation_arguments() -> None:
    cfg = ControllerConfig(Gains.pd(0.25, 0.03))
    with pytest.raises(CoreError, match=r"duration_s=0\.0"):
        simulate_discrete(cfg, StepSetPoint(), 0.0)
    with pytest.raises(CoreError, match="delay_samples=-1"):
        simulate_discrete(cfg, StepSetPoint(), 1.0, delay_samples=-1)
    with pytest.raises(CoreError, match="time_s: must be a one-dimensional"):
        simulate_continuous(Gains.pd(0.25, 0.03), StepSetPoint(), np.array([[0.0]]))
