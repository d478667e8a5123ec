import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fracpd_ros.core import CoreError, RotorParameters, RotorPlant, RotorState
from fracpd_ros.loop.rotor_sim import RotorSimConfig, RotorSimulator

J = 1.04e-3
KV = 1.45e-3


def test_without_options_it_steps_exactly_like_the_dts_plant() -> None:
    sim = RotorSimulator(RotorSimConfig())
    plant = RotorPlant(RotorParameters(), 0.006)
    for torque in np.linspace(-0.7, 0.7, 50):
        sim.apply(float(torque))
        assert sim.advance(0.006) == plant.step(float(torque))  # bit for bit


def test_the_drive_clamps_the_torque_and_rejects_non_finite_commands() -> None:
    sim = RotorSimulator(RotorSimConfig(torque_limit_nm=3.4))
    assert sim.apply(5.0) == 3.4
    assert sim.apply(-9.0) == -3.4
    with pytest.raises(CoreError, match="torque_nm=nan"):
        sim.apply(math.nan)
    assert sim.torque_nm == -3.4


def test_coulomb_friction_sticks_at_rest_below_the_breakaway_torque() -> None:
    sim = RotorSimulator(RotorSimConfig(coulomb_friction_nm=0.05), RotorState(1.0, 0.0))
    sim.apply(0.05)
    assert sim.advance(0.5) == RotorState(1.0, 0.0)


def test_coulomb_friction_accelerates_with_the_net_torque() -> None:
    # No viscous friction: θ = ½ (M − F_c)/J t² from rest.
    config = RotorSimConfig(RotorParameters(J, 0.0), coulomb_friction_nm=0.05)
    sim = RotorSimulator(config)
    sim.apply(0.15)
    state = sim.advance(0.2)
    assert_allclose(state.position, 0.5 * 0.1 / J * 0.2**2, rtol=1e-12)
    assert_allclose(state.velocity, 0.1 / J * 0.2, rtol=1e-12)


def test_a_coasting_rotor_stops_when_friction_has_taken_its_energy_and_stays() -> None:
    # ω₀ = 10 rad/s, no torque, F_c = 0.01 N·m, K_f = 0: stops at t* = J ω₀ / F_c = 1.04 s,
    # after θ = ½ ω₀ t*.
    config = RotorSimConfig(RotorParameters(J, 0.0), coulomb_friction_nm=0.01)
    sim = RotorSimulator(config, RotorState(0.0, 10.0))
    stop_s = J * 10.0 / 0.01
    state = sim.advance(2.0)
    assert state.velocity == 0.0
    assert_allclose(state.position, 0.5 * 10.0 * stop_s, rtol=1e-12)


def test_with_viscous_friction_the_stop_time_is_solved_exactly() -> None:
    config = RotorSimConfig(RotorParameters(J, KV), coulomb_friction_nm=0.02)
    sim = RotorSimulator(config, RotorState(0.0, 5.0))
    # ω(t) = ω∞ + (ω₀ − ω∞) e^{−t K_f/J} with ω∞ = −F_c/K_f reaches 0 at t*.
    final = -0.02 / KV
    stop_s = -math.log(final / (final - 5.0)) * J / KV
    before = RotorSimulator(config, RotorState(0.0, 5.0)).advance(stop_s * 0.999)
    assert before.velocity > 0.0
    state = sim.advance(stop_s + 0.3)
    assert state.velocity == 0.0
    moved = RotorPlant(RotorParameters(J, KV), stop_s, RotorState(0.0, 5.0)).step(-0.02)
    assert_allclose(state.position, moved.position, rtol=1e-12)


def test_sensors_quantise_the_angle_and_add_seeded_speed_noise() -> None:
    config = RotorSimConfig(encoder_resolution_rad=0.01, velocity_noise_rad_s=0.5, noise_seed=7)
    sim = RotorSimulator(config, RotorState(0.12345, 3.0))
    readings = [sim.measure() for _ in range(4000)]
    assert_allclose([r.position for r in readings], 0.12, rtol=1e-12)  # floor to 12 counts
    speeds = np.array([r.velocity for r in readings])
    assert abs(speeds.mean() - 3.0) < 0.05
    assert abs(speeds.std() - 0.5) < 0.05
    again = RotorSimulator(config, RotorState(0.12345, 3.0))
    assert [again.measure().velocity for _ in range(5)] == [r.velocity for r in readings[:5]]
    assert sim.state == RotorState(0.12345, 3.0)  # measuring does not disturb the rotor


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("coulomb_friction_nm", -1.0, "coulomb_friction_nm=-1.0"),
        ("torque_limit_nm", 0.0, r"torque_limit_nm=0.0: must be in \(0, inf\]"),
        ("encoder_resolution_rad", math.nan, "encoder_resolution_rad=nan"),
        ("velocity_noise_rad_s", -0.1, "velocity_noise_rad_s"),
        ("noise_seed", -1, "noise_seed=-1"),
    ],
)
def test_invalid_models_are_rejected(field: str, value: float, match: str) -> None:
    with pytest.raises(CoreError, match=match):
        RotorSimConfig(**{field: value})  # type: ignore[arg-type]
