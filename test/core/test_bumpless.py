import numpy as np
import pytest
from numpy.testing import assert_allclose

from fracpd_ros.core import ControllerConfig, CoreError, FractionalController, Gains

PD = ControllerConfig(Gains.pd(0.25, 3.236e-2), friction_kf=1.45e-3)
PDD = ControllerConfig(Gains.pdd_half(0.25, 3.527e-2, 0.127), friction_kf=1.45e-3)
PD_MU = ControllerConfig(Gains.pd_mu(0.25, 0.105, 0.8), friction_kf=1.45e-3)


def errors(n: int) -> list[tuple[float, float, float, float]]:
    rng = np.random.default_rng(3)
    return [(float(e), float(v), 0.0, float(w)) for e, v, w in rng.normal(size=(n, 3))]


@pytest.mark.parametrize(
    ("old", "new"), [(PD, PDD), (PDD, PD_MU), (PDD, PDD.with_gains(Gains.pdd_half(0.5, 0.05, 0.2)))]
)
def test_a_retune_with_transfer_starts_from_the_old_command_and_fades_to_the_new_law(
    old: ControllerConfig, new: ControllerConfig
) -> None:
    samples = errors(40)
    n = 10
    switched = FractionalController(old)
    before = FractionalController(old)  # the old law all along
    after = FractionalController(old)  # the new law, switched without transfer
    for sample in samples[:20]:
        switched.update(*sample)
        before.update(*sample)
        after.update(*sample)
    switched.reconfigure(new, transfer_samples=n)
    after.reconfigure(new)
    rows = [(switched.update(*s), before.update(*s), after.update(*s)) for s in samples[20:]]
    first, old_first, new_first = rows[0]
    assert first.effort == pytest.approx(old_first.effort, abs=1e-15)  # no torque jump
    offset = old_first.unsaturated - new_first.unsaturated
    for j, (out, _, plain) in enumerate(rows):
        expected = plain.unsaturated + offset * max(n - j, 0) / n
        assert out.unsaturated == pytest.approx(expected, abs=1e-12)
        assert out.transfer == pytest.approx(offset * max(n - j, 0) / n, abs=1e-12)
    # The error memory is carried over: after the fade the output is the new law's exactly.
    assert_allclose([r[0].effort for r in rows[n:]], [r[2].effort for r in rows[n:]], atol=1e-12)


def test_a_second_retune_during_a_fade_starts_from_the_command_in_force() -> None:
    samples = errors(30)
    c = FractionalController(PD)
    for s in samples[:10]:
        c.update(*s)
    c.reconfigure(PDD, transfer_samples=20)
    c.update(*samples[10])
    probe = FractionalController(PD)
    for s in samples[:10]:
        probe.update(*s)
    probe.reconfigure(PDD, transfer_samples=20)
    probe.update(*samples[10])
    expected = probe.update(*samples[11]).effort  # what it would send without the second retune
    c.reconfigure(PD_MU, transfer_samples=5)
    assert c.update(*samples[11]).effort == pytest.approx(expected, abs=1e-15)


def test_transfer_samples_must_be_a_non_negative_integer() -> None:
    c = FractionalController(PD)
    with pytest.raises(CoreError, match="transfer_samples=-1: must be an integer >= 0"):
        c.reconfigure(PDD, transfer_samples=-1)
    assert c.config is PD
