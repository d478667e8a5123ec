import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fracpd_ros.core import (
    ControllerConfig,
    CoreError,
    DerivativeSource,
    FractionalController,
    Gains,
    gl_derivative,
)

PDD = Gains.pdd_half(0.25, 0.035, 0.127)


def test_pd_law_from_measured_velocity() -> None:
    c = FractionalController(ControllerConfig(Gains.pd(0.25, 0.03), friction_kf=1.45e-3))
    out = c.update(1.0, 2.0, 0.2, 1.5)
    assert out.error == pytest.approx(0.8)
    assert out.proportional == pytest.approx(0.25 * 0.8)
    assert out.derivative == pytest.approx(0.03 * 0.5)
    assert out.fractional == 0.0
    assert out.friction == pytest.approx(1.45e-3 * 1.5)
    assert out.effort == pytest.approx(0.2 + 0.015 + 1.45e-3 * 1.5)
    assert not out.saturated


def test_pdd_half_term_is_the_gl_filter_of_the_error_eq7() -> None:
    c = FractionalController(ControllerConfig(PDD, sample_time_s=0.006, memory=6))
    rng = np.random.default_rng(0)
    errors = rng.normal(size=40)
    terms = [c.update(e, 0.0, 0.0, 0.0).fractional for e in errors]
    assert_allclose(terms, 0.127 * gl_derivative(errors, 0.5, 6, 0.006), rtol=1e-12)


def test_pd_mu_term_uses_order_mu_eq6() -> None:
    c = FractionalController(ControllerConfig(Gains.pd_mu(0.25, 0.105, 0.8), memory=6))
    outs = [c.update(1.0, 0.0, 0.0, 0.0) for _ in range(3)]
    assert_allclose([o.fractional for o in outs], 0.105 * gl_derivative(np.ones(3), 0.8, 6, 0.006))
    assert all(o.derivative == 0.0 for o in outs)


def test_difference_source_is_the_first_order_difference_of_the_error() -> None:
    cfg = ControllerConfig(Gains.pd(0.25, 0.03), derivative_source=DerivativeSource.DIFFERENCE)
    c = FractionalController(cfg)
    first = c.update(1.0, 99.0, 0.0, 99.0)  # velocities are ignored for the D term
    second = c.update(1.5, 99.0, 0.0, 99.0)
    assert first.derivative == pytest.approx(0.03 * 1.0 / 0.006)
    assert second.derivative == pytest.approx(0.03 * 0.5 / 0.006)


def test_saturation_clamps_the_output_not_the_memory() -> None:
    limited = FractionalController(ControllerConfig(PDD, effort_limit=0.1))
    free = FractionalController(ControllerConfig(PDD))
    for e in (1.0, 1.0, 0.01, 0.0):
        a = limited.update(e, 0.0, 0.0, 0.0)
        b = free.update(e, 0.0, 0.0, 0.0)
        assert a.unsaturated == pytest.approx(b.unsaturated)
        assert abs(a.effort) <= 0.1
        assert a.saturated == (abs(b.effort) > 0.1)


def test_a_non_finite_sample_is_rejected_and_changes_nothing() -> None:
    clean = FractionalController(ControllerConfig(PDD))
    poked = FractionalController(ControllerConfig(PDD))
    for e in (0.5, 0.7):
        clean.update(e, 0.1, 0.0, 0.0)
        poked.update(e, 0.1, 0.0, 0.0)
    for bad in ((math.nan, 0.0, 0.0, 0.0), (0.0, 0.0, math.inf, 0.0), (0.0, 0.0, 0.0, -math.inf)):
        with pytest.raises(CoreError, match="inputs must be finite"):
            poked.update(*bad)
    assert poked.update(0.9, 0.1, 0.0, 0.0) == clean.update(0.9, 0.1, 0.0, 0.0)


def test_overflowing_error_is_rejected_before_it_reaches_the_memory() -> None:
    c = FractionalController(ControllerConfig(PDD))
    with pytest.raises(CoreError, match="overflowed"):
        c.update(1.7e308, 0.0, -1.7e308, 0.0)
    assert c.update(1.0, 0.0, 0.0, 0.0) == FractionalController(ControllerConfig(PDD)).update(
        1.0, 0.0, 0.0, 0.0
    )


def test_reconfigure_keeps_the_error_memory() -> None:
    c = FractionalController(ControllerConfig(PDD))
    for e in (0.1, 0.2, 0.3):
        c.update(e, 0.0, 0.0, 0.0)
    retuned = Gains.pdd_half(0.25, 0.035, 0.2)
    c.reconfigure(ControllerConfig(retuned))
    out = c.update(0.4, 0.0, 0.0, 0.0)
    expected = 0.2 * gl_derivative([0.1, 0.2, 0.3, 0.4], 0.5, 6, 0.006)[-1]
    assert out.fractional == pytest.approx(expected)
    c.reset()
    assert c.update(0.4, 0.0, 0.0, 0.0).fractional == pytest.approx(0.2 * 0.4 / 0.006**0.5)


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"sample_time_s": -0.006}, r"sample_time_s=-0\.006: must be in \(0, inf\)"),
        ({"memory": 0}, r"memory=0: must be an integer >= 1"),
        ({"friction_kf": -1.0}, r"friction_kf=-1\.0: must be in \[0, inf\)"),
        ({"effort_limit": 0.0}, r"effort_limit=0\.0: must be in \(0, inf\]"),
        ({"effort_limit": math.nan}, r"effort_limit=nan: must be in \(0, inf\]"),
        ({"derivative_source": "encoder"}, r"derivative_source='encoder': must be one of"),
    ],
)
def test_bad_configuration_names_the_parameter(kwargs: dict[str, object], pattern: str) -> None:
    with pytest.raises(CoreError, match=pattern):
        ControllerConfig(PDD, **kwargs)  # type: ignore[arg-type]
