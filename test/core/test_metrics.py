import math
from collections.abc import Callable

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fracpd_ros.core import (
    CoreError,
    Tuning,
    step_metrics,
    step_response,
    tracking_metrics_from_series,
)


def bisect(f: Callable[[float], float], lo: float, hi: float) -> float:
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if (f(lo) > 0) == (f(mid) > 0):
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def test_pd_zeta_1_step_indexes_are_analytic() -> None:
    # θ = 1 − (1 − t) e^{−t}: overshoot e^{−2} at t = 2; settling where (t−1) e^{−t} = 0.02.
    m = step_metrics(Tuning.pd(1.0))

    def theta(t: float) -> float:
        return 1 - (1 - t) * math.exp(-t)

    settle = bisect(lambda t: (t - 1) * math.exp(-t) - 0.02, 3.0, 8.0)
    rise = bisect(lambda t: theta(t) - 0.9, 0.1, 2.0) - bisect(lambda t: theta(t) - 0.1, 0.0, 1.0)
    assert m.overshoot_pct == pytest.approx(100 * math.exp(-2), abs=1e-6)
    assert m.settling_time == pytest.approx(settle, abs=1e-4)
    assert m.rise_time == pytest.approx(rise, abs=1e-4)
    # E_s,ad = h Σ_{k≥1} M(kh)^2 with M = (t − 3) e^{−t}, h = 0.02.
    t = 0.02 * np.arange(1, 3001)
    assert m.settling_energy == pytest.approx(0.02 * np.sum(((t - 3) * np.exp(-t)) ** 2), rel=1e-8)
    assert m.stable
    assert m.settled


def test_unstable_and_unsettled_points_get_no_numbers() -> None:
    undamped = step_metrics(Tuning.pd(0.0))
    assert not undamped.settled
    assert math.isnan(undamped.settling_time)
    assert math.isnan(undamped.settling_energy)
    unstable = step_metrics(Tuning.pd_mu(1.95, 0.05))
    assert not unstable.stable or not unstable.settled


def test_rise_starting_within_the_first_grid_step_is_interpolated_from_the_origin() -> None:
    # PD^μ with μ near 2 and a large φ is above 10 % at the first grid sample (t_ad = 0.01).
    tuning = Tuning.pd_mu(1.8, 6.0)
    t_fine = np.linspace(1e-6, 3.0, 300_001)
    theta, _ = step_response(tuning, t_fine)
    assert theta[np.searchsorted(t_fine, 0.01)] > 0.1
    low = t_fine[np.argmax(theta >= 0.1)]
    high = t_fine[np.argmax(theta >= 0.9)]
    m = step_metrics(tuning)
    assert m.settled
    assert math.isfinite(m.rise_time)
    assert m.rise_time == pytest.approx(high - low, abs=0.01)  # within one grid step


def test_tracking_metrics_from_series() -> None:
    m = tracking_metrics_from_series(
        [0.0, -2.0, 1.0, 0.5], [0.1, -0.3, 0.2, 0.0], [True, True, False, False]
    )
    assert_allclose([m.e_max, m.e_mean, m.m_max, m.e_s], [2.0, 1.0, 0.3, 0.14])
    assert m.as_dict() == {"e_max": 2.0, "e_mean": 1.0, "m_max": 0.3, "e_s": m.e_s}
    with pytest.raises(CoreError, match="must be equal 1-D shapes"):
        tracking_metrics_from_series([0.0], [0.0, 1.0], [True])
