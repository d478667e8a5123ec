"""Serialized sample messages for the bag tests (built with the Jazzy typestore)."""

from __future__ import annotations

import json
from typing import TYPE_CHECKING

import numpy as np
import pytest

from fracpd_ros import topics
from fracpd_ros.bag import BagWriter, jazzy_typestore
from fracpd_ros.bag.custom_data import PARAMETER_CHANGES_KEY, PARAMETERS_KEY
from fracpd_ros.bag.messages import controller_state_cdr, trajectory_cdr
from fracpd_ros.core import PAPER_SAMPLE_TIME_S, simulate_discrete
from fracpd_ros.loop.controller_state import row, simulation_row
from fracpd_ros.loop.trajectory import profile_trajectory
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


PRE_START_SAMPLES = 5


def write_run_bag(  # noqa: PLR0913 - what the synthetic recording holds
    path: Path,
    law: str,
    duration_s: float,
    trajectory: str = "topic",
    *,
    lost: range = range(0),
    held: range = range(0),
    repeated: range = range(0),
) -> SimulationResult:
    """A bag of the paper's DTS run of ``law``, as recorder_node would store it.

    ``PRE_START_SAMPLES`` samples before the trajectory (trajectory_time NaN)
    come first; the run lasts ``duration_s``. ``trajectory``: ``topic`` records
    the trajectory message, ``parameters`` only the trajectory node's
    parameters, ``none`` neither. The run's samples ``lost`` are left out, those
    ``held`` are marked as held by the watchdog, those ``repeated`` written twice.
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
    nodes: dict[str, dict[str, object]] = {topics.node_path(topics.CONTROLLER_NODE): controller}
    if trajectory == "parameters":
        nodes[topics.node_path(topics.TRAJECTORY_NODE)] = {
            "joints": ["axis"],
            "profile": "trapezoid",
            "alpha": 0.2,
            "t_fin": 1.0,
            "theta_r": 80.0,
            "start_position": 0.0,
            "start_delay": 0.0,
        }
    ts = PAPER_SAMPLE_TIME_S
    with BagWriter(path) as writer:
        writer.add_topic(topics.CONTROLLER_STATE_TOPIC, ARRAY)
        if trajectory == "topic":
            writer.add_topic(topics.TRAJECTORY_TOPIC, TRAJECTORY)
            message = trajectory_cdr(profile_trajectory(paper_trajectory(), ("axis",)))
            writer.write(topics.TRAJECTORY_TOPIC, 0, message)
        for k in range(PRE_START_SAMPLES):
            idle = row({"stamp": k * ts, "sample": k, "live": 1.0, "effort": 0.0, "error": 0.0})
            writer.write(topics.CONTROLLER_STATE_TOPIC, k, controller_state_cdr(("axis",), idle))
        for k in range(result.time_s.size):
            if k in lost:
                continue
            sample = k + PRE_START_SAMPLES
            values = simulation_row(result, k, sample=sample, live=k not in held)
            stamp = round(sample * ts * 1e9)
            for _ in range(2 if k in repeated else 1):
                message = controller_state_cdr(("axis",), values)
                writer.write(topics.CONTROLLER_STATE_TOPIC, stamp, message)
        writer.set_custom_data(PARAMETERS_KEY, json.dumps(nodes))
        writer.set_custom_data(PARAMETER_CHANGES_KEY, "[]")
    return result


@pytest.fixture
def run_bag() -> Callable[..., SimulationResult]:
    """Writer of synthetic run bags (see :func:`write_run_bag`)."""
    return write_run_bag
