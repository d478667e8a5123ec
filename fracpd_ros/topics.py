"""Names of the loop's nodes and topics: the contract between simulator (or bridge) and controller.

Plain strings, no ROS import, so launchers such as ``fracpd-bringup`` and the
bag analysis share them with the nodes.
"""

from __future__ import annotations

from typing import Final

CONTROLLER_NODE: Final = "fracpd_controller"
SIMULATOR_NODE: Final = "rotor_sim"
TRAJECTORY_NODE: Final = "fracpd_trajectory"
RECORDER_NODE: Final = "fracpd_recorder"

JOINT_STATES_TOPIC: Final = "/joint_states"
ARRAY_COMMAND_TOPIC: Final = "/effort_controller/commands"
STATE_COMMAND_TOPIC: Final = "/joint_commands"
CLOCK_TOPIC: Final = "/clock"
DIAGNOSTICS_TOPIC: Final = "/diagnostics"
PARAMETER_EVENTS_TOPIC: Final = "/parameter_events"
TRAJECTORY_NAME: Final = "joint_trajectory"
"""The controller's trajectory topic, in its namespace (``~/joint_trajectory``)."""
CONTROLLER_STATE_NAME: Final = "controller_state"
"""The controller's state topic, in its namespace (``~/controller_state``)."""
TRAJECTORY_TOPIC: Final = f"/{CONTROLLER_NODE}/{TRAJECTORY_NAME}"
CONTROLLER_STATE_TOPIC: Final = f"/{CONTROLLER_NODE}/{CONTROLLER_STATE_NAME}"

RECORDED_TOPICS: Final = (
    JOINT_STATES_TOPIC,
    ARRAY_COMMAND_TOPIC,
    STATE_COMMAND_TOPIC,
    CONTROLLER_STATE_TOPIC,
    TRAJECTORY_TOPIC,
    DIAGNOSTICS_TOPIC,
)
"""What ``recorder_node`` records by default (plus ``/clock`` under sim time)."""


def node_path(name: str) -> str:
    """The fully qualified name of a node in the root namespace, as ``/parameter_events`` has it."""
    return name if name.startswith("/") else f"/{name}"
