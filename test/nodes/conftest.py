"""Fixtures of the loop-node tests: a DDS domain per test, an rclpy context, a probe node."""

from __future__ import annotations

import itertools
import time
from typing import TYPE_CHECKING, Any

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.utilities import try_shutdown

if TYPE_CHECKING:
    from collections.abc import Callable, Iterator

    from rclpy.publisher import Publisher
    from rclpy.qos import QoSProfile

# The loop tests' DDS domains (the recorder tests use 100-140).
_DOMAINS = itertools.count(160)
MAX_DOMAIN = 232


@pytest.fixture
def domain_id(monkeypatch: pytest.MonkeyPatch) -> int:
    """A DDS domain of this test's own, also for the processes it starts."""
    domain = next(_DOMAINS)
    assert domain <= MAX_DOMAIN, "more loop tests than DDS domains set aside for them"
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return domain


class Probe:
    """A test node and an executor that also spins the nodes under test."""

    def __init__(self, context: Context) -> None:
        self.context = context
        self.node = Node("probe", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self._nodes: list[Node] = []

    def add(self, node: Node) -> None:
        """Spin ``node`` too (destroyed with the probe)."""
        self._nodes.append(node)
        self.executor.add_node(node)

    def publisher(self, msg_type: Any, topic: str, qos: QoSProfile) -> Publisher:  # noqa: ANN401
        """A publisher on the probe node."""
        return self.node.create_publisher(msg_type, topic, qos)

    def listen(self, msg_type: Any, topic: str, qos: QoSProfile | int = 100) -> list[Any]:  # noqa: ANN401
        """Every message on ``topic`` from now on, in order."""
        received: list[Any] = []
        self.node.create_subscription(msg_type, topic, received.append, qos)
        return received

    def spin_until(self, done: Callable[[], bool], timeout_s: float = 10.0) -> bool:
        """Spin until ``done()`` or the timeout; whether it is done."""
        deadline = time.monotonic() + timeout_s
        while not done():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.01)
        return True

    def spin_for(self, seconds: float) -> None:
        """Spin for ``seconds`` of wall time."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.005)

    def close(self) -> None:
        """Destroy the nodes and the executor."""
        for node in (*self._nodes, self.node):
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()


def _context(domain: int, args: list[str] | None) -> Context:
    context = Context()
    rclpy.init(args=args, context=context, domain_id=domain)
    return context


@pytest.fixture
def probe(domain_id: int) -> Iterator[Probe]:
    """A probe in this test's domain; the context is shut down afterwards."""
    context = _context(domain_id, None)
    helper = Probe(context)
    yield helper
    helper.close()
    try_shutdown(context=context)


@pytest.fixture
def probe_with_args(domain_id: int) -> Iterator[Callable[[list[str]], Probe]]:
    """Makes probes whose context has command-line arguments (e.g. ``--params-file``)."""
    made: list[Probe] = []

    def make(args: list[str]) -> Probe:
        made.append(Probe(_context(domain_id, args)))
        return made[-1]

    yield make
    for helper in made:
        helper.close()
        try_shutdown(context=helper.context)
