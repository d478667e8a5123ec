import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fracpd_ros.core import CoreError, GLFilter, gl_dc_gain, gl_derivative, gl_weights


def binomial_weights(order: float, count: int) -> np.ndarray:
    # w_j = (-1)^j Γ(α+1) / (Γ(j+1) Γ(α-j+1)), Eq. 1, via the generalised binomial.
    out = []
    for j in range(count):
        c = 1.0
        for i in range(j):
            c *= (order - i) / (i + 1)
        out.append((-1) ** j * c)
    return np.array(out)


@pytest.mark.parametrize("order", [0.0, 0.3, 0.5, 0.8, 1.0, 1.2, 2.0])
def test_weights_follow_the_recursion_of_eq3_and_the_binomial_of_eq1(order: float) -> None:
    assert_allclose(gl_weights(order, 12), binomial_weights(order, 12), rtol=1e-13, atol=1e-15)


def test_integer_orders_give_finite_differences() -> None:
    assert_allclose(gl_weights(1.0, 4), [1.0, -1.0, 0.0, 0.0])
    assert_allclose(gl_weights(2.0, 4), [1.0, -2.0, 1.0, 0.0])
    assert_allclose(gl_weights(0.0, 3), [1.0, 0.0, 0.0])


def test_half_derivative_weights_of_the_paper_filter() -> None:
    # n = 6 weights of order 1/2: 1, -1/2, -1/8, -1/16, -5/128, -7/256.
    assert_allclose(gl_weights(0.5, 6), [1, -0.5, -0.125, -0.0625, -5 / 128, -7 / 256])


def test_dc_gain_of_the_truncated_half_derivative_at_6ms() -> None:
    expected = (1 - 0.5 - 0.125 - 0.0625 - 5 / 128 - 7 / 256) / math.sqrt(0.006)
    assert_allclose(gl_dc_gain(0.5, 6, 0.006), expected)
    assert gl_dc_gain(0.5, 6, 0.006) == pytest.approx(3.18, abs=0.01)


@pytest.mark.parametrize("order", [0.5, 0.8, 1.2])
def test_full_memory_derivative_of_a_ramp_converges_to_the_analytic_one(order: float) -> None:
    ts = 1e-3
    t = np.arange(2001) * ts
    d = gl_derivative(t, order, t.size, ts)
    exact = t[-1] ** (1.0 - order) / math.gamma(2.0 - order)
    # GL is first-order accurate: relative error ~ ts/t at t = 2 s.
    assert_allclose(d[-1], exact, rtol=2e-3)


def test_filter_matches_the_vectorised_form_through_many_wraps() -> None:
    rng = np.random.default_rng(1)
    x = rng.normal(size=200)
    for memory in (1, 2, 6, 17):
        gl = GLFilter(0.7, memory, 0.01)
        online = np.array([gl.update(v) for v in x])
        assert_allclose(online, gl_derivative(x, 0.7, memory, 0.01), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("memory", [3, 20])  # the deque and the array window
def test_history_is_newest_first_and_reset_loads_it(memory: int) -> None:
    gl = GLFilter(0.5, memory, 0.006)
    values = np.arange(1.0, memory + 2.0)
    for v in values:
        gl.update(v)
    assert_allclose(gl.history(), values[::-1][:memory])
    other = GLFilter(0.5, memory, 0.006)
    other.reset(gl.history()[:2])
    assert_allclose(other.history()[:3], [values[-1], values[-2], 0.0])
    other.reset(gl.history())
    assert other.update(5.0) == pytest.approx(gl.update(5.0))
    other.reset()
    assert_allclose(other.history(), np.zeros(memory))


def test_scaled_weights_are_read_only() -> None:
    gl = GLFilter(0.5, 6, 0.006)
    assert_allclose(gl.scaled_weights, gl_weights(0.5, 6) / 0.006**0.5)
    with pytest.raises(ValueError, match="read-only"):
        gl.scaled_weights[0] = 3.0


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"order": 2.5}, r"order=2\.5: must be in \[0, 2\]"),
        ({"order": -0.1}, r"order=-0\.1: must be in \[0, 2\]"),
        ({"memory": 0}, r"memory=0: must be an integer >= 1"),
        ({"memory": 2.0}, r"memory=2\.0: must be an integer >= 1"),
        ({"sample_time_s": 0.0}, r"sample_time_s=0\.0: must be in \(0, inf\)"),
        ({"sample_time_s": float("nan")}, r"sample_time_s=nan: must be a finite"),
    ],
)
def test_bad_arguments_name_the_parameter_value_and_range(
    kwargs: dict[str, float], pattern: str
) -> None:
    args = {"order": 0.5, "memory": 6, "sample_time_s": 0.006} | kwargs
    with pytest.raises(CoreError, match=pattern):
        GLFilter(**args)  # type: ignore[arg-type]


def test_non_finite_samples_are_rejected_by_the_vectorised_form() -> None:
    with pytest.raises(CoreError, match="samples: must all be finite"):
        gl_derivative([0.0, np.inf], 0.5, 6, 0.006)
