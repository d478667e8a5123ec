"""The row ``controller_node`` publishes on ``~/controller_state`` each sample, as plain data.

One home for the fields of the row, the layout of the ``std_msgs/Float64MultiArray``
that carries them and the column names they are read back under
(:mod:`fracpd_ros.bag.series`): the node, the bag analysis (through which
``fracpd-bringup`` reports), the benchmarks and the tests all use this module.

The message holds one row per joint. ``layout.dim[0]`` lists the joints and
``layout.dim[1]`` the fields of each row, each label comma-separated, with the
sizes and strides of the ``std_msgs/MultiArrayLayout`` convention (row-major:
``dim[0].stride`` = joints × fields, ``dim[1].stride`` = fields).
"""

from __future__ import annotations

import math
from enum import StrEnum
from typing import TYPE_CHECKING, Final, NamedTuple

from fracpd_ros.core import CoreError

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence

    from fracpd_ros.aliases import FloatArray, IntArray
    from fracpd_ros.core import SimulationResult
    from fracpd_ros.loop.joint_control import BankOutput
    from fracpd_ros.loop.trajectory import SetPointState

NS_PER_S: Final = 1_000_000_000
LABEL_SEPARATOR: Final = ","


class StateField(StrEnum):
    """The fields of a row, in their order in the message."""

    STAMP = "stamp"
    """Sample time, s (lockstep: the state's stamp; real time: the tick's ROS time)."""
    SAMPLE = "sample"
    """Number of this update since start-up."""
    TRAJECTORY_TIME = "trajectory_time"
    """Time since the running trajectory's start, s; NaN before any."""
    POSITION_REF = "position_ref"
    """θ_r, rad."""
    VELOCITY_REF = "velocity_ref"
    """ω_r, rad/s."""
    POSITION = "position"
    """θ at the sample time, rad."""
    VELOCITY = "velocity"
    """ω, rad/s."""
    ERROR = "error"
    """e = θ_r − θ, rad (NaN while the watchdog holds the joint)."""
    PROPORTIONAL = "proportional"
    """K_p e, N·m."""
    DERIVATIVE = "derivative"
    """K_d ė, N·m."""
    FRACTIONAL = "fractional"
    """K_hd D^½ e or K_fd D^μ e, N·m."""
    FRICTION = "friction"
    """K_f ω, N·m."""
    TRANSFER = "transfer"
    """Bumpless-retune offset, N·m."""
    UNSATURATED = "unsaturated"
    """Sum of the terms above, N·m."""
    EFFORT = "effort"
    """M*_r published, N·m."""
    SATURATED = "saturated"
    """1 if clamped to the effort limit."""
    LIVE = "live"
    """0 while the watchdog holds the joint at zero effort."""
    MISSED_DEADLINES = "missed_deadlines"
    """Periods skipped since start-up."""


STATE_FIELDS: Final = tuple(StateField)
"""The fields of a row, in order."""


class Dimension(NamedTuple):
    """One ``std_msgs/MultiArrayDimension``."""

    label: str
    size: int
    stride: int


def layout(joints: Sequence[str], fields: Sequence[str] = STATE_FIELDS) -> tuple[Dimension, ...]:
    """The two dimensions of a message with one row of ``fields`` per joint."""
    rows, width = len(joints), len(fields)
    return (
        Dimension(LABEL_SEPARATOR.join(joints), rows, rows * width),
        Dimension(LABEL_SEPARATOR.join(fields), width, width),
    )


def parse_layout(dims: Sequence[Dimension]) -> tuple[tuple[str, ...], tuple[str, ...]] | None:
    """Joints and fields of a two-dimensional labelled layout, or None if it is not one.

    A layout is labelled when each dimension's label lists as many names as its size.
    """
    if len(dims) != 2:  # noqa: PLR2004 - rows x columns
        return None
    names = [tuple(str(d.label).split(LABEL_SEPARATOR)) for d in dims]
    if any(len(n) != d.size for n, d in zip(names, dims, strict=True)):
        return None
    return names[0], names[1]


COLUMN_SEPARATOR: Final = "."


def column_name(joint: str, field: str) -> str:
    """The name a field of a joint is read back under: ``<joint>.<field>``."""
    return f"{joint}{COLUMN_SEPARATOR}{field}"


def column_joint(name: str) -> str:
    """The joint of a :func:`column_name` (joint names may hold the separator, fields do not)."""
    return name.rsplit(COLUMN_SEPARATOR, 1)[0]


def state_rows(  # noqa: PLR0913 - one sample, all it is made of
    sample_ns: IntArray,
    position: FloatArray,
    velocity: FloatArray,
    setpoint: SetPointState | None,
    output: BankOutput,
    *,
    sample: int,
    missed_deadlines: int,
) -> list[float]:
    """The rows of every joint for one sample, concatenated in joint order.

    Parameters
    ----------
    sample_ns : numpy.ndarray
        Sample time of each joint, ns.
    position, velocity : numpy.ndarray
        θ (rad) and ω (rad/s) the law was given.
    setpoint : SetPointState or None
        The set-point, None before every joint has reported (then NaN).
    output : BankOutput
        What the controllers computed.
    sample : int
        Update count since start-up.
    missed_deadlines : int
        Periods skipped since start-up.

    """
    nan = math.nan
    data: list[float] = []
    for i, out in enumerate(output.outputs):
        reference = (
            (nan, nan, nan)
            if setpoint is None
            else (
                float(setpoint.trajectory_time_s[i]),
                float(setpoint.position[i]),
                float(setpoint.velocity[i]),
            )
        )
        data += (
            float(sample_ns[i]) / NS_PER_S,
            float(sample),
            *reference,
            float(position[i]),
            float(velocity[i]),
            out.error,
            out.proportional,
            out.derivative,
            out.fractional,
            out.friction,
            out.transfer,
            out.unsaturated,
            out.effort,
            float(out.saturated),
            float(output.live[i]),
            float(missed_deadlines),
        )
    return data


def row(values: Mapping[str, float]) -> list[float]:
    """One row from named values (:class:`StateField` names), NaN for the fields not given."""
    if unknown := set(values) - set(STATE_FIELDS):
        msg = f"values: {sorted(unknown)} are not controller-state fields"
        raise CoreError(msg)
    return [float(values.get(name, math.nan)) for name in STATE_FIELDS]


def simulation_row(
    result: SimulationResult, k: int, *, sample: int, live: bool = True
) -> list[float]:
    """The row a controller would publish for sample ``k`` of a simulation (DTS or CTS).

    The simulation has no per-term breakdown or counters: those fields are NaN,
    but for ``sample`` (the update count), ``live`` and 0 missed deadlines.
    """
    return row(
        {
            StateField.STAMP: float(result.time_s[k]),
            StateField.SAMPLE: float(sample),
            StateField.TRAJECTORY_TIME: float(result.time_s[k] - result.motion_start_s),
            StateField.POSITION_REF: float(result.reference[k]),
            StateField.VELOCITY_REF: float(result.reference_velocity[k]),
            StateField.POSITION: float(result.position[k]),
            StateField.VELOCITY: float(result.velocity[k]),
            StateField.ERROR: float(result.error[k]),
            StateField.EFFORT: float(result.command[k]),
            StateField.LIVE: float(live),
            StateField.MISSED_DEADLINES: 0.0,
        }
    )
