"""``loop_monitor_node``: records one trajectory run from ``~/controller_state`` into JSON.

Subscribes ``/fracpd_controller/controller_state`` (reliable, keep-last 10000,
so a slow reader loses nothing a reliable writer has sent), reads the joint and
field names from the layout labels, keeps every row whose ``trajectory_time``
is >= 0 and exits once every joint has reached ``duration`` seconds of
trajectory time, after writing ``output``::

    {"joints": [...], "fields": [...], "rows": {joint: [[value per field], ...]},
     "received_ns": [steady-clock receipt time of each message with a recorded row]}

It prints ``ready`` on stdout when its subscription has matched a publisher,
so a launcher can start the trajectory only then. ``fracpd-bringup`` computes
its metrics from this file.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Final

from rclpy.logging import get_logger
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

from fracpd_ros import topics
from fracpd_ros.core.parameters import MONITOR_PARAMETERS, monitor_settings
from fracpd_ros.nodes import common

if TYPE_CHECKING:
    from rclpy.context import Context
    from rclpy.parameter import Parameter

NODE_NAME: Final = "fracpd_monitor"
RECORD_QOS: Final = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10000, reliability=ReliabilityPolicy.RELIABLE
)
MATCH_POLL_S: Final = 0.02
TIME_TOLERANCE_S: Final = 1e-9


class LoopMonitorNode(Node):
    """Collects one run's controller states (see the module notes)."""

    def __init__(
        self, *, context: Context | None = None, parameter_overrides: list[Parameter] | None = None
    ) -> None:
        super().__init__(NODE_NAME, context=context, parameter_overrides=parameter_overrides)
        self._log = get_logger(self.get_name())
        settings = monitor_settings(common.declare(self, MONITOR_PARAMETERS))
        self._output = Path(settings.output)
        self._duration_s = settings.duration_s
        self._joints: list[str] = []
        self._fields: list[str] = []
        self._rows: dict[str, list[list[float]]] = {}
        self._received_ns: list[int] = []
        self._done: set[str] = set()
        self._steady = common.steady_clock()
        self._subscription = self.create_subscription(
            Float64MultiArray, topics.CONTROLLER_STATE_TOPIC, self._on_state, RECORD_QOS
        )
        self._ready = False
        self.create_timer(MATCH_POLL_S, self._on_poll, clock=self._steady)
        self._log.info(
            f"ready: recording {self._subscription.topic_name} for {self._duration_s:g} s of "
            f"trajectory time into {self._output}"
        )

    @property
    def finished(self) -> bool:
        """Whether the run has been recorded and written."""
        return bool(self._joints) and len(self._done) == len(self._joints)

    def _on_poll(self) -> None:
        if not self._ready and self._subscription.get_publisher_count() > 0:
            self._ready = True
            sys.stdout.write("ready\n")
            sys.stdout.flush()

    def _on_state(self, msg: Float64MultiArray) -> None:
        if self.finished:
            return
        dims = msg.layout.dim
        if not self._joints:
            self._joints = dims[0].label.split(",")
            self._fields = dims[1].label.split(",")
            self._rows = {joint: [] for joint in self._joints}
        width = len(self._fields)
        data = list(msg.data)
        if len(data) != len(self._joints) * width:
            self._log.error(f"ignored a state of {len(data)} values for {self._joints}")
            return
        clock = self._fields.index("trajectory_time")
        received = self._steady.now().nanoseconds
        recorded = False
        for i, joint in enumerate(self._joints):
            row = data[i * width : (i + 1) * width]
            tau = row[clock]
            if math.isfinite(tau) and tau >= -TIME_TOLERANCE_S and joint not in self._done:
                recorded = True
                self._rows[joint].append(row)
                if tau >= self._duration_s - TIME_TOLERANCE_S:
                    self._done.add(joint)
        if recorded:
            self._received_ns.append(received)
        if len(self._done) == len(self._joints):
            record = {
                "joints": self._joints,
                "fields": self._fields,
                "rows": self._rows,
                "received_ns": self._received_ns,
            }
            self._output.write_text(json.dumps(record))
            self._log.info(f"wrote {self._output}")


def main(args: list[str] | None = None) -> int:
    """Run ``loop_monitor_node`` until the run is recorded (0) or a signal (0); 1 on bad input."""
    return common.run("loop_monitor_node", LoopMonitorNode, args)


if __name__ == "__main__":
    sys.exit(main())
