import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fracpd_ros.core import ControllerConfig, CoreError, FractionalController, Gains
from fracpd_ros.loop.joint_control import (
    ControllerBank,
    DeadlineMonitor,
    JointStateBuffer,
    checked_efforts,
)

MS = 1_000_000
PDD = ControllerConfig(Gains.pdd_half(0.25, 3.527e-2, 0.127), friction_kf=1.45e-3)


def test_states_are_matched_by_name_in_any_order_and_other_joints_ignored() -> None:
    buffer = JointStateBuffer(("a", "b"))
    updated = buffer.update(["x", "b", "a"], [9.0, 2.0, 1.0], [9.0, 20.0, 10.0], 5 * MS, 6 * MS)
    assert updated == (1, 0)
    assert_allclose(buffer.position, [1.0, 2.0])
    assert_allclose(buffer.velocity, [10.0, 20.0])
    assert list(buffer.stamp_ns) == [5 * MS, 5 * MS]


@pytest.mark.parametrize(
    ("names", "positions", "velocities", "match"),
    [
        (["a"], [1.0, 2.0], [0.0], "1 names, 2 positions"),
        (["a"], [1.0], [], "1 names, 1 positions, 0 velocities"),
        (["a", "a"], [1.0, 1.0], [0.0, 0.0], "repeat a joint"),
        (["a"], [math.nan], [0.0], "a position=nan"),
        (["a"], [0.0], [math.inf], "velocity=inf"),
    ],
)
def test_bad_states_are_rejected_and_nothing_is_stored(
    names: list[str], positions: list[float], velocities: list[float], match: str
) -> None:
    buffer = JointStateBuffer(("a",))
    buffer.update(["a"], [0.5], [0.1], MS, MS)
    with pytest.raises(CoreError, match=match):
        buffer.update(names, positions, velocities, 2 * MS, 2 * MS)
    assert (buffer.position[0], buffer.velocity[0], buffer.stamp_ns[0]) == (0.5, 0.1, MS)


def test_a_non_finite_value_of_another_joint_does_not_matter() -> None:
    buffer = JointStateBuffer(("a",))
    assert buffer.update(["other", "a"], [math.nan, 1.0], [math.nan, 0.0], MS, MS) == (0,)


def test_freshness_uses_the_receipt_time_and_extrapolation_the_stamp() -> None:
    buffer = JointStateBuffer(("a", "b"))
    buffer.update(["a"], [1.0], [100.0], stamp_ns=48 * MS, received_ns=50 * MS)
    assert list(buffer.fresh(120 * MS, 0.1)) == [True, False]  # b never reported
    assert list(buffer.fresh(151 * MS, 0.1)) == [False, False]
    # 3 ms after the measurement at 100 rad/s: 0.3 rad further; the age is capped.
    assert_allclose(buffer.extrapolated_position(51 * MS, 0.006)[0], 1.3)
    assert_allclose(buffer.extrapolated_position(90 * MS, 0.006)[0], 1.6)
    assert_allclose(buffer.extrapolated_position(40 * MS, 0.006)[0], 1.0)  # a stamp ahead of us


def test_each_joint_has_its_own_memory_and_matches_a_single_controller() -> None:
    bank = ControllerBank(("a", "b"), PDD)
    single = FractionalController(PDD)
    live = np.array([True, True])
    for k in range(10):
        out = bank.update(np.array([0.1 * k, 0.0]), np.zeros(2), np.zeros(2), np.zeros(2), live)
        assert out.outputs[0] == single.update(0.1 * k, 0.0, 0.0, 0.0)
        assert out.efforts[1] == 0.0


def test_the_watchdog_gives_zero_effort_and_a_fresh_start_on_recovery() -> None:
    bank = ControllerBank(("a",), PDD)
    on, off = np.array([True]), np.array([False])
    for _ in range(5):
        bank.update(np.ones(1), np.zeros(1), np.zeros(1), np.zeros(1), on)
    held = bank.update(np.ones(1), np.zeros(1), np.zeros(1), np.zeros(1), off)
    assert held.efforts == (0.0,)
    assert not held.live[0]
    assert math.isnan(held.outputs[0].error)
    back = bank.update(np.ones(1), np.zeros(1), np.zeros(1), np.zeros(1), on)
    # Restarted at rest: the same as the very first sample of a new controller.
    assert back.outputs[0] == FractionalController(PDD).update(1.0, 0.0, 0.0, 0.0)


def test_checked_efforts_pass_finite_in_limit_values_only() -> None:
    assert checked_efforts([0.1, -3.4], 3.4) == (0.1, -3.4)
    for bad in ([math.nan], [3.5], [-math.inf]):
        with pytest.raises(CoreError, match="must be finite and within"):
            checked_efforts(bad, 3.4)


def test_the_deadline_monitor_counts_skipped_periods_and_early_runs() -> None:
    monitor = DeadlineMonitor(0.006)
    runs = [0, 6, 12, 25, 30, 31, 36]  # ms: slots 0 1 2 (3 missed) 4 5 (5 again: early) 6
    missed = [monitor.tick(t * MS) for t in runs]
    assert missed == [0, 0, 0, 1, 0, 0, 0]
    assert (monitor.runs, monitor.missed, monitor.early) == (7, 1, 1)
    assert monitor.max_lateness_s == pytest.approx(0.001)
