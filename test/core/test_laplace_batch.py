import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fracpd_ros.core import (
    CoreError,
    FractionalLoop,
    LoopBatch,
    StepMetricsBatch,
    Term,
    TermBatch,
    Tuning,
    step_metrics,
    step_metrics_batch,
    step_response,
    step_responses,
)

T = np.linspace(0.01, 60.0, 700)


def pd_mu_batch(mu: float, phis: list[float]) -> LoopBatch:
    return LoopBatch(TermBatch((mu,), np.array(phis)[:, None]))


@pytest.mark.parametrize(
    "tunings",
    [
        # Fast path (unique upper zero) next to integer-only rows with real poles,
        # which go to the full search.
        [Tuning.pdd_half(z, p) for z, p in [(0.3, 0.8), (1.5, 0.0), (1.0, 0.0), (0.0, 0.0)]],
        [Tuning.pd_mu(1.0, p) for p in (0.5, 2.0, 3.4, 8.0)],
        [Tuning.pd_mu(0.99, p) for p in (0.05, 5.8, 7.5)],
        [Tuning.pd_mu(0.01, p) for p in (0.0, 1.0, 8.0)],
    ],
)
def test_batch_poles_and_stability_match_the_single_loop(tunings: list[Tuning]) -> None:
    orders = tuple(t.order for t in tunings[0].derivative_terms())
    gains = np.array([[t.gain for t in tu.derivative_terms()] for tu in tunings])
    batch = LoopBatch(TermBatch(orders, gains))
    for row, tuning in enumerate(tunings):
        single = FractionalLoop(tuning.derivative_terms())
        poles = batch.poles[row][~np.isnan(batch.poles[row])]
        assert_allclose(
            np.sort_complex(poles), np.sort_complex(single.poles), rtol=1e-9, atol=1e-12
        )
        assert batch.stable[row] == single.stable


def test_exact_batch_inversion_equals_the_single_loop_and_interpolation_is_close() -> None:
    batch = pd_mu_batch(0.8, [0.5, 3.75, 8.0])
    numerator = TermBatch((1.0,), np.ones((3, 1)))
    exact = batch.inverses([numerator], T, log_step=None)[0]
    smooth = batch.inverses([numerator], T)[0]
    for row, phi in enumerate([0.5, 3.75, 8.0]):
        single = FractionalLoop((Term(phi, 0.8),)).inverse((Term(1.0, 1.0),), T)
        assert_allclose(exact[row], single, atol=1e-12)
    assert_allclose(smooth, exact, atol=1e-6)


def test_batched_step_responses_match_step_response() -> None:
    tunings = [Tuning.pdd_half(1.09, 2.0), Tuning.pdd_half(0.2, 6.0)]
    batch = LoopBatch(TermBatch((1.0, 0.5), np.array([[2.18, 2.0], [0.4, 6.0]])))
    theta, torque = step_responses(batch, T)
    for row, tuning in enumerate(tunings):
        single_theta, single_torque = step_response(tuning, T)
        assert_allclose(theta[row], single_theta, atol=1e-6)
        assert_allclose(torque[row], single_torque, atol=1e-5 * np.max(np.abs(single_torque)))


def test_rows_keep_the_poles_and_a_batch_checks_its_numerators() -> None:
    batch = pd_mu_batch(1.2, [0.0, 1.0, 2.0])
    stable = batch.rows(batch.stable)
    assert stable.size == 2
    assert_allclose(stable.poles, batch.poles[1:])
    with pytest.raises(CoreError, match="has 1 members, the loops 2"):
        stable.inverses([TermBatch((1.0,), np.ones((1, 1)))], T)
    with pytest.raises(CoreError, match=r"order must be in \[-1, 3\)"):
        stable.inverses([TermBatch((3.5,), np.ones((2, 1)))], T)
    with pytest.raises(CoreError, match="log_step"):
        stable.inverses([TermBatch((1.0,), np.ones((2, 1)))], T, log_step=0.0)


def test_term_batch_rejects_bad_shapes_and_values() -> None:
    with pytest.raises(CoreError, match=r"must be \(B, 2\)"):
        TermBatch((1.0, 0.5), np.ones((3, 1)))
    with pytest.raises(CoreError, match="finite"):
        TermBatch((1.0,), np.array([[math.nan]]))
    with pytest.raises(CoreError, match=r"order must be in \[0, 2\]"):
        LoopBatch(TermBatch((2.5,), np.ones((1, 1))))


def test_step_metrics_batch_keeps_the_order_of_mixed_laws() -> None:
    tunings = [
        Tuning.pd_mu(0.8, 3.75),
        Tuning.pdd_half(1.02, 1.0),
        Tuning.pd(0.0),
        Tuning.pd_mu(0.9, 2.46),
        Tuning.pd_mu(0.01, 1.0),
    ]
    batch = step_metrics_batch(tunings)
    assert len(batch) == len(tunings)
    for i, tuning in enumerate(tunings):
        exact, fast = step_metrics(tuning), batch[i]
        assert (fast.stable, fast.settled) == (exact.stable, exact.settled)
        for name in ("settling_time", "rise_time", "overshoot_pct", "settling_energy"):
            assert_allclose(getattr(fast, name), getattr(exact, name), rtol=1e-6, equal_nan=True)


def test_step_metrics_batch_checks_its_input() -> None:
    with pytest.raises(CoreError, match="at least one Tuning"):
        step_metrics_batch([])
    with pytest.raises(CoreError, match="horizon_ad"):
        step_metrics_batch([Tuning.pd(1.0)], horizon_ad=-1.0)
    with pytest.raises(CoreError, match="does not match settling_time"):
        StepMetricsBatch(
            np.zeros(2), np.zeros(3), np.zeros(2), np.zeros(2), np.ones(2, bool), np.ones(2, bool)
        )
    with pytest.raises(CoreError, match="at least one"):
        StepMetricsBatch.concatenate([])
