import math
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fracpd_ros.core import (
    ControllerConfig,
    DerivativeSource,
    Gains,
    RotorParameters,
    RotorPlant,
    gl_dc_gain,
)
from fracpd_ros.paper import reference as ref
from fracpd_ros.paper.tables import paper_dts_config, trajectory_gains
from fracpd_ros.tuning import TuningError, fair_pd, law_response
from fracpd_ros.tuning.baseline import dts_rows
from fracpd_ros.tuning.frequency import (
    added_stiffness,
    controller_response,
    gl_response,
    sampled_plant_response,
)

J = 1.04e-3
FRICTIONLESS = RotorParameters(inertia_kgm2=J, viscous_friction=0.0)


def test_continuous_pd_crossover_and_phase_margin_are_analytic() -> None:
    kp, kd = 0.25, 0.032
    r = law_response(ControllerConfig(Gains.pd(kp, kd)), FRICTIONLESS)
    # |kp + j kd w| = J w² at the crossover; PM = atan(kd w / kp).
    w = math.sqrt((kd**2 + math.sqrt(kd**4 + 4 * J**2 * kp**2)) / (2 * J**2))
    assert r.margins.crossover_rad_s == pytest.approx(w, rel=1e-9)
    assert r.margins.phase_margin_deg == pytest.approx(math.degrees(math.atan(kd * w / kp)))
    assert r.gl_dc_gain == 0.0
    assert r.effective_stiffness == kp


def test_controller_response_is_eq_10() -> None:
    omega = np.array([0.5, 5.0, 50.0])
    gains = Gains.pdd_half(0.25, 0.035, 0.127)
    expected = 0.25 + 0.035 * 1j * omega + 0.127 * np.sqrt(1j * omega)
    assert_allclose(controller_response(gains, omega), expected, rtol=1e-12)


def test_long_gl_filter_approaches_the_fractional_operator() -> None:
    omega = np.array([10.0, 30.0, 100.0])
    filtered = gl_response(0.5, 20000, 1e-4, omega)  # memory 2 s, Ts·ω <= 0.01
    assert_allclose(filtered, np.sqrt(1j * omega), rtol=0.02)
    assert gl_response(0.5, 6, 0.006, [1e-9])[0] == pytest.approx(gl_dc_gain(0.5, 6, 0.006))


def test_sampled_plant_is_the_z_transform_of_the_core_rotor() -> None:
    # Unit torque pulse into the core's exact-ZOH rotor (friction, half compensated).
    rotor, kf, ts, steps = RotorParameters(), 0.7e-3, 0.006, 30000
    plant = RotorPlant(rotor, ts)
    theta, omega = np.zeros(steps + 1), np.zeros(steps + 1)
    for k in range(steps):
        torque = (1.0 if k == 0 else 0.0) + kf * omega[k]
        theta[k + 1], omega[k + 1] = plant.step(torque)
    w = np.array([0.7, 7.0, 70.0])
    z_inv = np.exp(-1j * np.outer(w, np.arange(steps + 1)) * ts)
    position, velocity = sampled_plant_response(rotor, kf, ts, w)
    assert_allclose(z_inv @ omega, velocity, rtol=1e-9)
    # θ integrates: compare its first difference, Σ (θ_k − θ_{k−1}) z^{−k} = (1 − z^{−1}) P_θ.
    assert_allclose(z_inv @ np.diff(theta, prepend=0.0), (1 - z_inv[:, 1]) * position, rtol=1e-9)


def test_paper_gl_filters_add_stiffness_and_the_fair_pd_matches_it() -> None:
    gains = trajectory_gains()
    pdd = paper_dts_config(gains["pdd_half"])
    pd_mu = paper_dts_config(gains["pd_mu"])
    # Σ w_j / Ts^α at Ts = 6 ms, n = 6: 3.177 s^-1/2 and 3.543 s^-0.8.
    assert added_stiffness(pdd) == pytest.approx(gains["pdd_half"].khd * 3.17706, rel=1e-5)
    assert added_stiffness(pd_mu) == pytest.approx(gains["pd_mu"].kfd * 3.54267, rel=1e-5)
    assert added_stiffness(pdd) > 1.5 * ref.KP_NM_PER_RAD
    baseline = fair_pd(pdd, ref.TUNING_INERTIA_KGM2)
    assert baseline.kp == pytest.approx(ref.KP_NM_PER_RAD + added_stiffness(pdd))
    assert baseline.kd == pytest.approx(2 * math.sqrt(baseline.kp * ref.TUNING_INERTIA_KGM2))
    # The implemented controller's static gain is that stiffness, the continuous one K_p.
    r = law_response(pdd, RotorParameters())
    assert abs(r.controller_implemented[0]) == pytest.approx(baseline.kp, rel=1e-3)
    static = controller_response(pdd.gains, [1e-9])[0]
    assert static.real == pytest.approx(ref.KP_NM_PER_RAD, rel=1e-4)
    with pytest.raises(TuningError, match="zeta=-1"):
        fair_pd(pdd, ref.TUNING_INERTIA_KGM2, zeta=-1.0)


def test_implemented_loop_tends_to_the_continuous_one_as_ts_shrinks() -> None:
    config = ControllerConfig(Gains.pd(0.25, 0.032), sample_time_s=1e-5, friction_kf=1.45e-3)
    r = law_response(config, RotorParameters(), np.logspace(-1, 2, 300))
    assert_allclose(r.open_loop_implemented, r.open_loop, rtol=2e-3)
    assert r.margins_implemented.phase_margin_deg == pytest.approx(
        r.margins.phase_margin_deg, abs=0.05
    )
    difference = replace(config, derivative_source=DerivativeSource.DIFFERENCE)
    slow = law_response(difference, RotorParameters(), np.logspace(-1, 2, 300))
    assert_allclose(slow.open_loop_implemented, r.open_loop, rtol=2e-3)


def test_sampling_costs_phase_margin() -> None:
    for gains in trajectory_gains().values():
        r = law_response(paper_dts_config(gains), RotorParameters())
        assert r.margins_implemented.phase_margin_deg < r.margins.phase_margin_deg


def test_bad_frequencies() -> None:
    with pytest.raises(TuningError, match="omega"):
        controller_response(Gains.pd(0.25, 0.03), [0.0, 1.0])


def test_fair_pd_tracks_as_well_as_the_fractional_laws_in_dts() -> None:
    rows = {row.label: row for row in dts_rows()}
    assert list(rows) == ["pd", "pd_mu", "fair_pd_for_pd_mu", "pdd_half", "fair_pd_for_pdd_half"]
    for law in ("pd_mu", "pdd_half"):
        law_row, fair = rows[law], rows[f"fair_pd_for_{law}"]
        assert fair.printed is None
        assert fair.effective_stiffness == pytest.approx(law_row.effective_stiffness)
        # Most of the fractional laws' DTS advantage over PD_1.0 is the added stiffness.
        assert fair.metrics.e_max < 1.02 * law_row.metrics.e_max
        assert fair.metrics.e_max < 0.5 * rows["pd"].metrics.e_max
        assert_allclose(law_row.metrics.e_max, law_row.printed[0], rtol=0.03)  # type: ignore[index]
