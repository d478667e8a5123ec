"""Names of the loop's topics: the contract between simulator (or hardware bridge) and controller.

Plain strings, no ROS import, so launchers such as ``fracpd-bringup`` share them
with the nodes.
"""

from typing import Final

JOINT_STATES_TOPIC: Final = "/joint_states"
ARRAY_COMMAND_TOPIC: Final = "/effort_controller/commands"
STATE_COMMAND_TOPIC: Final = "/joint_commands"
CLOCK_TOPIC: Final = "/clock"
DIAGNOSTICS_TOPIC: Final = "/diagnostics"
CONTROLLER_NAME: Final = "fracpd_controller"
TRAJECTORY_TOPIC: Final = f"/{CONTROLLER_NAME}/joint_trajectory"
CONTROLLER_STATE_TOPIC: Final = f"/{CONTROLLER_NAME}/controller_state"
