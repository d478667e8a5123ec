"""``fracpd-bringup``: the closed loop in ROS 2, law by law, against the core's DTS and the paper.

For each law it starts, as separate processes from the installed executables,
``recorder_node`` (first, so it is stopped last), ``rotor_sim_node`` and
``controller_node`` (Table 3 gains) and, once the recorder listens,
``trajectory_node`` (the paper's trapezoid). The recorder stops by itself once
the run (t_fin + 0.5 s of trajectory time) is in its bag; the other nodes are
then stopped with SIGINT. The run's Table 4 indexes come from the bag through
:func:`fracpd_ros.bag.analysis.analyze_bag`, the code ``fracpd-analyze`` runs,
and are printed next to the core's DTS of the same configuration
(:func:`~fracpd_ros.core.simulation.simulate_discrete`) and the paper's DTS row.

Exit status: 0 when every run completed; 1 when one failed (the message names
the node, with the end of its log); 2 for an invalid option (nothing started);
128 + the signal number (130, 143) on SIGINT or SIGTERM, after stopping the
nodes. Temporary folders are removed on every exit.

DDS stays on this machine: the children get ``ROS_AUTOMATIC_DISCOVERY_RANGE=
LOCALHOST`` (unless ``--discovery-range`` widens it), no static peers, and a
``ROS_DOMAIN_ID`` of this process's choosing (unless ``--domain-id``).

In ``lockstep`` the simulator owns ``/clock``, the controller, the trajectory
node and the recorder use sim time, and commands are stamped ``JointState``
(exact attribution); in ``realtime`` everything runs on the wall clock with the
default ``Float64MultiArray`` commands. This package does not import ROS.
"""

from fracpd_ros.bringup.cli import main
from fracpd_ros.bringup.errors import BringupError
from fracpd_ros.bringup.processes import (
    Child,
    Interrupted,
    Launch,
    StopFlag,
    child_environment,
    executable,
)
from fracpd_ros.bringup.runs import LawRun, RunSpec, controller_values, run_law

__all__ = [
    "BringupError",
    "Child",
    "Interrupted",
    "Launch",
    "LawRun",
    "RunSpec",
    "StopFlag",
    "child_environment",
    "controller_values",
    "executable",
    "main",
    "run_law",
]
