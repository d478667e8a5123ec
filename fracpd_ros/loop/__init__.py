"""The loop logic behind the nodes, ROS-free: what a node does between two messages.

- :mod:`.parameters`: the nodes' parameter specs, validated as a whole into
  settings objects, and the params-file they load;
- :mod:`.trajectory`: joint trajectories as set-points, with ros2_control
  joint_trajectory_controller semantics;
- :mod:`.joint_control`: the latest joint states, the per-joint controller bank
  with its watchdog, and the deadline monitor;
- :mod:`.controller_state`: the row published on ``~/controller_state``;
- :mod:`.health`: counters and conditions behind ``/diagnostics``;
- :mod:`.rotor_sim`: the simulated drive and rotor;
- :mod:`.lockstep`: the simulator's side of the lockstep handshake.

Depends on the numerical core and numpy (and PyYAML for params-files);
invalid values raise the core's :class:`~fracpd_ros.core.CoreError`, whose
message names the parameter, the value and what is allowed.
"""
