"""Serialized sample messages for the bag tests (built with the Jazzy typestore)."""

from __future__ import annotations

import json
from typing import TYPE_CHECKING

import numpy as np
import pytest

from fracpd_ros.bag import BagWriter, jazzy_typestore
from fracpd_ros.core import PAPER_SAMPLE_TIME_S, simulate_discrete
from fracpd_ros.core.trajectory import profile_trajectory
from fracpd_ros.paper.tables import paper_dts_config, paper_trajectory, trajectory_gains

if TYPE_CHECKING:
    from collections.abc import Callable
    from pathlib import Path

    from fracpd_ros.core import SimulationResult

JOINT_STATE = "sensor_msgs/msg/JointState"
ARRAY = "std_msgs/msg/Float64MultiArray"
TRAJECTORY = "trajectory_msgs/msg/JointTrajectory"
Sample = tuple[str, str, int, bytes]


def joint_state(k: int) -> bytes:
    """JointState of sample k: stamp k ms, position k/10 rad."""
    store = jazzy_typestore()
    types = store.types
    stamp = types["builtin_interfaces/msg/Time"](sec=k // 1000, nanosec=(k % 1000) * 1_000_000)
    message = types[JOINT_STATE](
        header=types["std_msgs/msg/Header"](stamp=stamp, frame_id=""),
        name=["axis"],
        position=np.array([k / 10.0]),
        velocity=np.array([1.0]),
        effort=np.array([-k / 100.0]),
    )
    return bytes(store.serialize_cdr(message, JOINT_STATE))


def float_array(values: list[float], labels: list[str] | None = None) -> bytes:
    """Float64MultiArray with one dimension per value when ``labels`` are given."""
    store = jazzy_typestore()
    types = store.types
    dimension = types["std_msgs/msg/MultiArrayDimension"]
    dims = [dimension(label=label, size=1, stride=1) for label in labels or []]
    message = types[ARRAY](
        layout=types["std_msgs/msg/MultiArrayLayout"](dim=dims, data_offset=0),
        data=np.array(values, dtype=np.float64),
    )
    return bytes(store.serialize_cdr(message, ARRAY))


def samples(count: int) -> list[Sample]:
    """(topic, type, receive time ns, CDR) interleaved on two topics, 1 ms apart."""
    rows: list[Sample] = []
    for k in range(count):
        rows.append(("/joint_states", JOINT_STATE, 1_000_000 * k, joint_state(k)))
        rows.append(("/command", ARRAY, 1_000_000 * k + 500, float_array([0.01 * k])))
    return rows


@pytest.fixture
def sample_messages() -> Callable[[int], list[Sample]]:
    """Factory of interleaved sample messages."""
    return samples


@pytest.fixture
def float_array_cdr() -> Callable[[list[float], list[str] | None], bytes]:
    """Serializer of Float64MultiArray messages."""
    return float_array


STATE_FIELDS = (
    "stamp",
    "sample",
    "trajectory_time",
    "position_ref",
    "velocity_ref",
    "position",
    "velocity",
    "error",
    "effort",
)
"""Columns of the controller state rows written by the synthetic runs (a subset of the node's)."""
PRE_START_SAMPLES = 5


def controller_state(joint: str, rows: list[tuple[float, ...]]) -> bytes:
    """A ``~/controller_state`` message: one row per joint, layout labels as the node writes."""
    store = jazzy_typestore()
    types = store.types
    dimension = types["std_msgs/msg/MultiArrayDimension"]
    layout = types["std_msgs/msg/MultiArrayLayout"](
        dim=[
            dimension(label=joint, size=1, stride=len(STATE_FIELDS)),
            dimension(label=",".join(STATE_FIELDS), size=len(STATE_FIELDS), stride=1),
        ],
        data_offset=0,
    )
    data = np.array([v for row in rows for v in row], dtype=np.float64)
    message = types[ARRAY](layout=layout, data=data)
    return bytes(store.serialize_cdr(message, ARRAY))


def write_run_bag(
    path: Path, law: str, duration_s: float, trajectory: str = "topic", lost: range = range(0)
) -> SimulationResult:
    """A bag of the paper's DTS run of ``law``, as recorder_node would store it.

    ``PRE_START_SAMPLES`` samples before the trajectory (trajectory_time NaN)
    come first; the run lasts ``duration_s``. ``trajectory``: ``topic`` records
    the trajectory message, ``parameters`` only the trajectory node's
    parameters, ``none`` neither. The run's samples ``lost`` are left out.
    """
    gains = trajectory_gains()[law]
    result = simulate_discrete(paper_dts_config(gains), paper_trajectory(), duration_s)
    controller = {
        "law": law,
        "gain_form": "dimensional",
        "kp": gains.kp,
        "kd": gains.kd,
        "khd": gains.khd,
        "kfd": gains.kfd,
        "mu": gains.mu,
        "joints": ["axis"],
        "use_sim_time": True,
    }
    nodes: dict[str, dict[str, object]] = {"/fracpd_controller": controller}
    if trajectory == "parameters":
        nodes["/fracpd_trajectory"] = {
            "joints": ["axis"],
            "profile": "trapezoid",
            "alpha": 0.2,
            "t_fin": 1.0,
            "theta_r": 80.0,
            "start_position": 0.0,
            "start_delay": 0.0,
        }
    nan = float("nan")
    ts = PAPER_SAMPLE_TIME_S
    with BagWriter(path) as writer:
        writer.add_topic("/fracpd_controller/controller_state", ARRAY)
        if trajectory == "topic":
            writer.add_topic("/fracpd_controller/joint_trajectory", TRAJECTORY)
            writer.write("/fracpd_controller/joint_trajectory", 0, paper_trajectory_message())
        for k in range(PRE_START_SAMPLES):
            row = (k * ts, float(k), nan, nan, nan, 0.0, 0.0, 0.0, 0.0)
            writer.write("/fracpd_controller/controller_state", k, controller_state("axis", [row]))
        for k, t in enumerate(result.time_s):
            if k in lost:
                continue
            row = (
                (k + PRE_START_SAMPLES) * ts,
                float(k + PRE_START_SAMPLES),
                float(t),
                float(result.reference[k]),
                float(result.reference_velocity[k]),
                float(result.position[k]),
                float(result.velocity[k]),
                float(result.error[k]),
                float(result.command[k]),
            )
            stamp = round((k + PRE_START_SAMPLES) * ts * 1e9)
            writer.write(
                "/fracpd_controller/controller_state", stamp, controller_state("axis", [row])
            )
        writer.set_custom_data("fracpd.parameters", json.dumps(nodes))
        writer.set_custom_data("fracpd.parameter_changes", "[]")
    return result


def paper_trajectory_message() -> bytes:
    """The paper's trapezoid as trajectory_node sends it (cubic Hermite breakpoints)."""
    store = jazzy_typestore()
    types = store.types
    points = []
    for point in profile_trajectory(paper_trajectory(), ("axis",)).points:
        sec, nanosec = divmod(round(point.time_from_start_s * 1e9), 1_000_000_000)
        points.append(
            types["trajectory_msgs/msg/JointTrajectoryPoint"](
                positions=np.array(point.positions),
                velocities=np.array(point.velocities),
                accelerations=np.array([]),
                effort=np.array([]),
                time_from_start=types["builtin_interfaces/msg/Duration"](sec=sec, nanosec=nanosec),
            )
        )
    stamp = types["builtin_interfaces/msg/Time"](sec=0, nanosec=0)
    message = types[TRAJECTORY](
        header=types["std_msgs/msg/Header"](stamp=stamp, frame_id=""),
        joint_names=["axis"],
        points=points,
    )
    return bytes(store.serialize_cdr(message, TRAJECTORY))


@pytest.fixture
def run_bag() -> Callable[..., SimulationResult]:
    """Writer of synthetic run bags (see :func:`write_run_bag`)."""
    return write_run_bag
