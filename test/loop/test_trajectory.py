from collections.abc import Sequence

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fracpd_ros.aliases import FloatArray
from fracpd_ros.core import CoreError, StepSetPoint, TrapezoidalProfile
from fracpd_ros.loop.trajectory import (
    Interpolation,
    JointTrajectory,
    SetPointState,
    TrajectoryFollower,
    TrajectoryPoint,
    profile_trajectory,
)

Floats = tuple[float, ...]

MS = 1_000_000
T0 = 10_000 * MS  # an arbitrary start on the sampling clock


def point(t: float, p: Floats, v: Floats = (), a: Floats = ()) -> TrajectoryPoint:
    return TrajectoryPoint(t, p, v, a)


def follow(
    trajectory: JointTrajectory, start_ns: int, times_ns: Sequence[int], first_ns: int = 0
) -> list[SetPointState]:
    joints = trajectory.joint_names
    f = TrajectoryFollower(joints)
    f.sample([first_ns] * len(joints), np.zeros(len(joints)))
    f.submit(trajectory, start_ns)
    return [f.sample([t] * len(joints), np.zeros(len(joints))) for t in times_ns]


@pytest.mark.parametrize(
    ("points", "match"),
    [
        (
            (point(0.0, (0.0,)), point(0.0, (1.0,))),
            r"points\[1\].time_from_start=0.0 s: must be strictly greater",
        ),
        ((point(0.5, (0.0,)), point(0.2, (1.0,))), r"points\[1\].time_from_start=0.2 s"),
        ((point(-0.1, (0.0,)),), r"points\[0\].time_from_start=-0.1 s: must be finite and >= 0"),
        ((point(0.0, (0.0, 1.0)),), r"points\[0\].positions: 2 values for 1 joint names"),
        ((point(0.0, (np.nan,)),), r"points\[0\].positions=\[nan\]: must all be finite"),
        (
            (point(0.0, (0.0,), (1.0,)), point(1.0, (1.0,))),
            r"points\[1\].velocities: 0 values, expected 1",
        ),
        (
            (point(0.0, (0.0,)), point(1.0, (1.0,), (0.0,))),
            r"points\[1\].velocities: 1 values, expected none",
        ),
        ((point(0.0, (0.0,), (), (1.0,)),), "accelerations without velocities"),
        ((point(1.0, (1.0,), (0.5,)),), r"the last point must be at rest"),
        ((TrajectoryPoint(1.0, (1.0,), effort=(0.1,)),), r"points\[0\].effort: feed-forward"),
    ],
)
def test_invalid_trajectories_are_rejected_naming_the_field(
    points: tuple[TrajectoryPoint, ...], match: str
) -> None:
    with pytest.raises(CoreError, match=match):
        JointTrajectory(("rotor",), points)


@pytest.mark.parametrize(
    ("names", "match"), [((), "one or more"), (("a", "a"), "named twice"), (("",), "non-empty")]
)
def test_invalid_joint_names_are_rejected(names: tuple[str, ...], match: str) -> None:
    with pytest.raises(CoreError, match=match):
        JointTrajectory(names, ())


def test_joints_are_matched_by_name_and_unknown_or_missing_ones_rejected() -> None:
    trajectory = JointTrajectory(("b", "a"), (point(0.0, (2.0, 1.0)),))
    assert trajectory.for_joints(("a", "b")).points[0].positions == (1.0, 2.0)
    with pytest.raises(CoreError, match=r"\['b'\] not controlled here"):
        trajectory.for_joints(("a", "c"))
    with pytest.raises(CoreError, match=r"\['c'\] missing"):
        trajectory.for_joints(("a", "b", "c"))


def test_interpolation_follows_the_fields_the_points_carry() -> None:
    assert JointTrajectory(("j",), (point(0, (0.0,)),)).interpolation is Interpolation.LINEAR
    cubic = JointTrajectory(("j",), (point(0, (0.0,), (0.0,)),))
    assert cubic.interpolation is Interpolation.CUBIC
    quintic = JointTrajectory(("j",), (point(0, (0.0,), (0.0,), (0.0,)),))
    assert quintic.interpolation is Interpolation.QUINTIC


def _polynomial(coefficients: Floats, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    poly = np.polynomial.polynomial
    c = np.asarray(coefficients)
    values = [poly.polyval(t, poly.polyder(c, order)) for order in range(3)]
    return (np.asarray(values[0]), np.asarray(values[1]), np.asarray(values[2]))


@pytest.mark.parametrize(
    ("fields", "coefficients"),
    [
        ((False, False), (0.5, -2.0)),
        ((True, False), (0.1, 0.7, -3.0, 1.5)),
        ((True, True), (0.3, -0.2, 1.1, 2.0, -1.7, 0.6)),
    ],
)
def test_each_interpolation_reproduces_its_polynomial_exactly(
    fields: tuple[bool, bool], coefficients: Floats
) -> None:
    # Linear carries a line, cubic Hermite a cubic, quintic a quintic, between any points.
    knots = np.array([0.0, 0.4, 1.0])
    p, v, a = _polynomial(coefficients, knots)
    with_v, with_a = fields
    points = [
        point(t, (pk,), (vk,) if with_v else (), (ak,) if with_a else ())
        for t, pk, vk, ak in zip(knots, p, v, a, strict=True)
    ]
    rest = point(2.0, (p[-1],), (0.0,) if with_v else (), (0.0,) if with_a else ())
    trajectory = JointTrajectory(("j",), (*points, rest))
    times = np.linspace(0.0, 0.999, 37)
    got = follow(trajectory, T0, [T0 + round(t * 1e9) for t in times], first_ns=T0)
    p, v, a = _polynomial(coefficients, times)
    assert_allclose([g.position[0] for g in got], p, atol=1e-12)
    assert_allclose([g.velocity[0] for g in got], v, atol=1e-10)
    if with_a:
        assert_allclose([g.acceleration[0] for g in got], a, atol=1e-8)


def test_the_paper_trapezoid_is_carried_exactly_by_four_cubic_points() -> None:
    profile = TrapezoidalProfile(alpha=0.2, duration_s=1.0, displacement_rad=80.0)
    trajectory = profile_trajectory(profile, ("rotor",))
    assert [p.time_from_start_s for p in trajectory.points] == [0.0, 0.2, 0.8, 1.0]
    assert trajectory.interpolation is Interpolation.CUBIC
    k = np.arange(300)
    got = follow(
        trajectory, 0, [T0 + int(i) * 6 * MS for i in k], first_ns=T0
    )  # stamp 0: start at the first sample
    expected = profile.sample(k * 0.006)
    assert_allclose([g.position[0] for g in got], expected.position, atol=1e-11)
    assert_allclose([g.velocity[0] for g in got], expected.velocity, atol=1e-11)
    assert_allclose([g.trajectory_time_s[0] for g in got], k * 0.006, atol=1e-12)


def test_after_the_last_point_the_set_point_holds_it() -> None:
    trajectory = JointTrajectory(("j",), (point(0.0, (0.0,)), point(0.5, (2.0,))))
    got = follow(trajectory, T0, [T0 + 600 * MS, T0 + 60_000 * MS], first_ns=T0)
    for g in got:
        assert (g.position[0], g.velocity[0], g.acceleration[0]) == (2.0, 0.0, 0.0)


def test_a_single_point_at_time_zero_is_a_step() -> None:
    step = profile_trajectory(StepSetPoint(amplitude_rad=1.5), ("j",))
    assert len(step.points) == 1
    got = follow(step, T0, [T0 - MS, T0, T0 + MS], first_ns=T0 - 2 * MS)
    assert [g.position[0] for g in got] == [0.0, 1.5, 1.5]  # jumps at the stamp, T0
    assert [g.velocity[0] for g in got] == [0.0, 0.0, 0.0]


def test_a_future_start_waits_then_moves_from_the_set_point_to_the_first_point() -> None:
    # The held position is 1 rad; the trajectory starts at 2 s, its point is 3 rad 1 s later.
    f = TrajectoryFollower(("j",))
    f.sample([0], np.array([1.0]))
    f.submit(JointTrajectory(("j",), (point(1.0, (3.0,), (0.0,)),)), 2_000 * MS)
    at = [f.sample([t * MS], np.array([0.0])) for t in (1000, 1999, 2000, 2500, 3000, 4000)]
    assert [g.position[0] for g in at[:2]] == [1.0, 1.0]  # the hold goes on until the start
    assert np.isnan(at[0].trajectory_time_s[0])
    # Cubic from (1 rad, 0) at the start (2 s) to (3 rad, 0) at 3 s: 1 + 2(3s² − 2s³).
    s = np.array([0.0, 0.5, 1.0, 1.0])
    assert_allclose([g.position[0] for g in at[2:]], 1.0 + 2.0 * (3 * s**2 - 2 * s**3), atol=1e-12)
    assert_allclose([g.trajectory_time_s[0] for g in at[2:]], [0.0, 0.5, 1.0, 2.0])


def test_a_new_trajectory_replaces_the_running_one_continuously() -> None:
    f = TrajectoryFollower(("j",))
    f.sample([0], np.array([0.0]))
    f.submit(JointTrajectory(("j",), (point(0.0, (0.0,), (0.0,)), point(1.0, (10.0,), (0.0,)))), 0)
    before = f.sample([500 * MS], np.array([0.0]))  # starts here: 0.5 s later it is at 0
    mid = f.sample([1000 * MS], np.array([0.0]))
    f.submit(JointTrajectory(("j",), (point(0.5, (0.0,), (0.0,)),)), 0)
    after = f.sample([1000 * MS], np.array([0.0]))
    assert before.position[0] == 0.0
    # The hand-over sample equals the old set-point (position, velocity): no jump.
    assert_allclose(after.position, mid.position, atol=1e-12)
    assert_allclose(after.velocity, mid.velocity, atol=1e-12)
    assert_allclose(f.sample([1500 * MS], np.array([0.0])).position, [0.0], atol=1e-12)


def test_an_empty_trajectory_stops_where_the_set_point_is() -> None:
    f = TrajectoryFollower(("j",))
    f.sample([0], np.array([0.0]))
    f.submit(JointTrajectory(("j",), (point(0.0, (0.0,)), point(1.0, (4.0,)))), 0)
    f.sample([0], np.array([0.0]))
    f.submit(JointTrajectory(("j",), ()), 0)
    held = [f.sample([t * MS], np.array([0.0])) for t in (300, 5000)]
    assert [h.position[0] for h in held] == [pytest.approx(1.2)] * 2  # where it was at 300 ms
    assert [h.velocity[0] for h in held] == [0.0, 0.0]
    assert not f.has_trajectory


def test_joints_keep_their_own_columns_whatever_the_message_order() -> None:
    f = TrajectoryFollower(("a", "b"))
    f.sample([0, 0], np.array([0.0, 0.0]))
    f.submit(JointTrajectory(("b", "a"), (point(0.0, (20.0, 10.0)),)), 0)
    assert_allclose(f.sample([MS, MS], np.zeros(2)).position, [10.0, 20.0])


def test_before_any_trajectory_the_first_measured_position_is_held() -> None:
    f = TrajectoryFollower(("j",))
    first = f.sample([0], np.array([0.7]))
    later = f.sample([MS], np.array([5.0]))
    assert first.position[0] == later.position[0] == 0.7
    assert np.isnan(later.trajectory_time_s[0])


def test_submit_rejects_a_negative_start_and_changes_nothing() -> None:
    f = TrajectoryFollower(("j",))
    f.sample([0], np.array([1.0]))
    with pytest.raises(CoreError, match="start_time_ns=-1"):
        f.submit(JointTrajectory(("j",), (point(0.0, (3.0,)),)), -1)
    with pytest.raises(CoreError, match="not controlled here"):
        f.submit(JointTrajectory(("x",), (point(0.0, (3.0,)),)), 0)
    assert f.sample([MS], np.array([0.0])).position[0] == 1.0
