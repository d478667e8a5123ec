import pytest

from fracpd_ros.core import CoreError
from fracpd_ros.loop.lockstep import LockstepGate


def test_samples_are_stamped_on_the_grid_and_matched_exactly() -> None:
    gate = LockstepGate(0.006, 0.02)
    assert gate.stamp_ns == 0
    assert gate.accepts_stamped(0)
    gate.advance()
    gate.advance()
    assert (gate.sample, gate.stamp_ns) == (2, 12_000_000)
    assert gate.accepts_stamped(12_000_000)
    assert not gate.accepts_stamped(6_000_000)  # a late answer to the previous sample
    assert not gate.accepts_stamped(12_000_001)


def test_a_state_is_re_published_after_the_resend_timeout_only() -> None:
    gate = LockstepGate(0.006, 0.02)
    gate.published(10.0)
    assert not gate.resend_due(10.019)
    assert gate.resend_due(10.0201)
    gate.resent(10.0201)
    assert not gate.resend_due(10.039)
    assert gate.resend_due(10.0402)
    assert gate.resends_total == 1


def test_invalid_timing_is_rejected() -> None:
    with pytest.raises(CoreError, match="sample_time_s=0"):
        LockstepGate(0.0, 0.02)
    with pytest.raises(CoreError, match="resend_timeout_s=-1"):
        LockstepGate(0.006, -1.0)


def test_clock_messages_can_be_spaced_in_sim_time() -> None:
    every = LockstepGate(0.006, 0.02)
    spaced = LockstepGate(0.006, 0.02, clock_period_s=0.03)
    due_every, due_spaced = [], []
    for _ in range(12):
        due_every.append(every.clock_due())
        due_spaced.append(spaced.clock_due())
        every.advance()
        spaced.advance()
    assert all(due_every)
    assert [k for k, due in enumerate(due_spaced) if due] == [0, 5, 10]  # t = 0, 30, 60 ms
