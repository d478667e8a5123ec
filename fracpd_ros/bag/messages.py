"""The package's own messages as CDR bytes, for writing bags without ROS (``rosbags``).

What ``controller_node`` and ``trajectory_node`` publish, serialized with the
Jazzy typestore exactly as a recorder stores them: a simulation written into a
bag is analysed by the code that analyses a recorded run.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Final

import numpy as np

from fracpd_ros.bag.series import FLOAT64_ARRAY, NS_PER_S
from fracpd_ros.bag.writer import jazzy_typestore
from fracpd_ros.loop.controller_state import STATE_FIELDS, layout

if TYPE_CHECKING:
    from collections.abc import Sequence

    from fracpd_ros.loop.trajectory import JointTrajectory

JOINT_TRAJECTORY: Final = "trajectory_msgs/msg/JointTrajectory"


def _cdr(message: Any, msgtype: str) -> bytes:  # noqa: ANN401 - rosbags messages are dynamic
    return bytes(jazzy_typestore().serialize_cdr(message, msgtype))


def controller_state_cdr(
    joints: Sequence[str], data: Sequence[float], fields: Sequence[str] = STATE_FIELDS
) -> bytes:
    """A ``~/controller_state`` message: ``data`` holds one row of ``fields`` per joint."""
    if len(data) != len(joints) * len(fields):
        msg = f"data: {len(data)} values for {len(joints)} joints x {len(fields)} fields"
        raise ValueError(msg)
    types = jazzy_typestore().types
    dimension = types["std_msgs/msg/MultiArrayDimension"]
    message = types[FLOAT64_ARRAY](
        layout=types["std_msgs/msg/MultiArrayLayout"](
            dim=[dimension(*d) for d in layout(joints, fields)], data_offset=0
        ),
        data=np.asarray(data, dtype=np.float64),
    )
    return _cdr(message, FLOAT64_ARRAY)


def _time(types: Any, nanoseconds: int, name: str) -> Any:  # noqa: ANN401
    return types[name](*divmod(nanoseconds, NS_PER_S))


def trajectory_cdr(trajectory: JointTrajectory, start_ns: int = 0) -> bytes:
    """A ``trajectory_msgs/JointTrajectory`` stamped ``start_ns`` (0: start now), as sent."""
    types = jazzy_typestore().types
    points = [
        types["trajectory_msgs/msg/JointTrajectoryPoint"](
            positions=np.array(p.positions, dtype=np.float64),
            velocities=np.array(p.velocities, dtype=np.float64),
            accelerations=np.array(p.accelerations, dtype=np.float64),
            effort=np.array([], dtype=np.float64),
            time_from_start=_time(
                types, round(p.time_from_start_s * NS_PER_S), "builtin_interfaces/msg/Duration"
            ),
        )
        for p in trajectory.points
    ]
    header = types["std_msgs/msg/Header"](
        stamp=_time(types, start_ns, "builtin_interfaces/msg/Time"), frame_id=""
    )
    message = types[JOINT_TRAJECTORY](
        header=header, joint_names=list(trajectory.joint_names), points=points
    )
    return _cdr(message, JOINT_TRAJECTORY)
