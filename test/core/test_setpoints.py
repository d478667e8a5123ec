import numpy as np
import pytest
from numpy.testing import assert_allclose

from fracpd_ros.core import CoreError, StepSetPoint, TrapezoidalProfile


def test_paper_trapezoid_phases() -> None:
    p = TrapezoidalProfile(alpha=0.2, duration_s=1.0, displacement_rad=80.0)
    a = 80.0 / (0.2 * 0.8)
    s = p.sample(np.array([-0.1, 0.1, 0.2, 0.5, 0.9, 1.0, 1.3]))
    assert_allclose(s.position[[0, 5, 6]], [0.0, 80.0, 80.0], atol=1e-12)
    assert_allclose(s.position[1], 0.5 * a * 0.1**2)
    assert_allclose(s.velocity[[2, 3]], [p.cruise_velocity, p.cruise_velocity])
    assert p.cruise_velocity == pytest.approx(100.0)
    assert_allclose(s.position[4], 80.0 - 0.5 * a * 0.1**2)
    assert_allclose(s.acceleration[[1, 3, 4, 6]], [a, 0.0, -a, 0.0])
    assert_allclose(s.velocity[[0, 5, 6]], 0.0, atol=1e-12)


def test_trapezoid_position_is_continuous_and_the_integral_of_velocity() -> None:
    p = TrapezoidalProfile(
        alpha=0.3, duration_s=2.0, displacement_rad=-5.0, start_time_s=0.5, start_position_rad=1.0
    )
    t = np.linspace(0.0, 3.0, 30001)
    s = p.sample(t)
    assert_allclose(
        np.diff(s.position) / np.diff(t), 0.5 * (s.velocity[1:] + s.velocity[:-1]), atol=1e-6
    )
    assert_allclose(s.position[[0, -1]], [1.0, -4.0])


def test_step_setpoint() -> None:
    s = StepSetPoint(amplitude_rad=2.0, time_s=0.1, start_position_rad=1.0).sample([0.0, 0.1, 1.0])
    assert_allclose(s.position, [1.0, 3.0, 3.0])
    assert_allclose(s.velocity, 0.0)


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"alpha": 0.5}, r"alpha=0\.5: must be in \(0, 0\.5\)"),
        ({"alpha": 0.0}, r"alpha=0\.0: must be in \(0, 0\.5\)"),
        ({"duration_s": 0.0}, r"duration_s=0\.0: must be in \(0, inf\)"),
        ({"displacement_rad": float("inf")}, r"displacement_rad=inf: must be a finite"),
    ],
)
def test_bad_trapezoid(kwargs: dict[str, float], pattern: str) -> None:
    with pytest.raises(CoreError, match=pattern):
        TrapezoidalProfile(**kwargs)
