"""Per-joint bookkeeping of a controller: latest states, controller bank, watchdog, deadlines.

What ``controller_node`` does between receiving a message and publishing one,
without ROS: :class:`JointStateBuffer` keeps the latest valid state of each
controlled joint (joint order in a message does not matter, other joints are
ignored), :class:`ControllerBank` runs one :class:`FractionalController` per joint
with a per-joint watchdog, and :class:`DeadlineMonitor` counts missed periods.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from fracpd_ros.core import checks
from fracpd_ros.core.controller import ControllerConfig, ControlOutput, FractionalController
from fracpd_ros.core.errors import CoreError

if TYPE_CHECKING:
    from collections.abc import Sequence

    from fracpd_ros.aliases import BoolArray, FloatArray, IntArray


NEVER_NS = -(2**62)
"""Receipt time of a joint that has never had a state (older than any timeout)."""


def _joint_names(joints: Sequence[str]) -> tuple[str, ...]:
    names = tuple(joints)
    if not names or not all(names) or len(set(names)) != len(names):
        msg = f"joints={list(names)!r}: must be one or more distinct, non-empty names"
        raise CoreError(msg)
    return names


class JointStateBuffer:
    """Latest valid position, velocity, stamp and receipt time of each controlled joint.

    Parameters
    ----------
    joints : sequence of str
        The controlled joints, in array order.

    """

    __slots__ = ("_index", "_joints", "position", "received_ns", "stamp_ns", "velocity")

    def __init__(self, joints: Sequence[str]) -> None:
        self._joints = _joint_names(joints)
        self._index = {name: i for i, name in enumerate(self._joints)}
        n = len(self._joints)
        self.position: FloatArray = np.zeros(n)
        """θ in rad."""
        self.velocity: FloatArray = np.zeros(n)
        """ω in rad/s."""
        self.stamp_ns: IntArray = np.zeros(n, dtype=np.int64)
        """Measurement time (the message stamp), ns."""
        self.received_ns: IntArray = np.full(n, NEVER_NS, dtype=np.int64)
        """Local receipt time, ns (``NEVER_NS`` before the first state)."""

    @property
    def joints(self) -> tuple[str, ...]:
        """The controlled joints."""
        return self._joints

    def update(
        self,
        names: Sequence[str],
        positions: Sequence[float],
        velocities: Sequence[float],
        stamp_ns: int,
        received_ns: int,
    ) -> tuple[int, ...]:
        """Store the controlled joints of one JointState; the indices updated.

        Raises
        ------
        CoreError
            Lengths differ from ``names``, a name repeats, or a controlled
            joint's position or velocity is not finite; nothing is stored.

        """
        count = len(names)
        if len(positions) != count or len(velocities) != count:
            msg = (
                f"joint state: {count} names, {len(positions)} positions, "
                f"{len(velocities)} velocities (each must have one per name)"
            )
            raise CoreError(msg)
        if len(set(names)) != count:
            msg = f"joint state: names {list(names)!r} repeat a joint"
            raise CoreError(msg)
        found = [(self._index[n], k) for k, n in enumerate(names) if n in self._index]
        for _, k in found:
            if not (math.isfinite(positions[k]) and math.isfinite(velocities[k])):
                msg = (
                    f"joint state: {names[k]} position={positions[k]!r}, "
                    f"velocity={velocities[k]!r} must be finite"
                )
                raise CoreError(msg)
        for i, k in found:
            self.position[i] = positions[k]
            self.velocity[i] = velocities[k]
            self.stamp_ns[i] = stamp_ns
            self.received_ns[i] = received_ns
        return tuple(i for i, _ in found)

    def extrapolated_position(self, now_ns: int, max_age_s: float) -> FloatArray:
        """θ carried to ``now_ns`` with the measured speed: θ + ω·(now − stamp), rad.

        The stamp is the measurement time, so the delivery delay (which jitters
        by a fraction of a millisecond under load, ω times that in angle) does not
        enter; this needs the publisher's clock to agree with ours (one machine, or
        synchronised clocks). The age is clipped to [0, ``max_age_s``] so that a
        clock offset cannot carry the angle far.
        """
        age_s = np.clip((now_ns - self.stamp_ns) / 1e9, 0.0, max_age_s)
        return self.position + self.velocity * age_s

    def fresh(self, now_ns: int, timeout_s: float) -> BoolArray:
        """Which joints had a state within ``timeout_s`` seconds before ``now_ns``."""
        return (now_ns - self.received_ns) <= round(timeout_s * 1e9)


class BankOutput(NamedTuple):
    """One update of every joint: the outputs, and which joints were live."""

    outputs: tuple[ControlOutput, ...]
    live: BoolArray
    """False where the watchdog held the joint at zero effort."""

    @property
    def efforts(self) -> tuple[float, ...]:
        """M*_r per joint, N·m."""
        return tuple(o.effort for o in self.outputs)


_IDLE = ControlOutput(0.0, 0.0, math.nan, 0.0, 0.0, 0.0, 0.0, saturated=False)
"""Output of a joint held by the watchdog: zero effort, no error known."""


class ControllerBank:
    """One controller per joint, same configuration, each with its own memory.

    A joint whose state is not fresh gets zero effort and no update; when its
    state comes back its controller restarts at rest (its memory describes the
    errors before the outage, not the samples just before now).

    Parameters
    ----------
    joints : sequence of str
        Joint names, in array order.
    config : ControllerConfig
        The law and its discrete implementation, for every joint.

    """

    __slots__ = ("_controllers", "_joints", "_live")

    def __init__(self, joints: Sequence[str], config: ControllerConfig) -> None:
        self._joints = _joint_names(joints)
        self._controllers = tuple(FractionalController(config) for _ in self._joints)
        self._live = np.zeros(len(self._joints), dtype=bool)

    @property
    def config(self) -> ControllerConfig:
        """The configuration in force."""
        return self._controllers[0].config

    def reconfigure(self, config: ControllerConfig, *, transfer_samples: int = 0) -> None:
        """Switch every joint to ``config`` (see :meth:`FractionalController.reconfigure`)."""
        for controller in self._controllers:
            controller.reconfigure(config, transfer_samples=transfer_samples)

    def update(
        self,
        position_ref: FloatArray,
        velocity_ref: FloatArray,
        position: FloatArray,
        velocity: FloatArray,
        fresh: BoolArray,
    ) -> BankOutput:
        """One sample for every joint: arrays of shape ``(joints,)`` in rad, rad/s.

        Raises
        ------
        CoreError
            From a controller (a non-finite input); joints before it have been
            updated, which only matters in a run that is being rejected anyway.

        """
        outputs = []
        for i, controller in enumerate(self._controllers):
            if not fresh[i]:
                self._live[i] = False
                outputs.append(_IDLE)
                continue
            if not self._live[i]:
                controller.reset()
                self._live[i] = True
            outputs.append(
                controller.update(
                    float(position_ref[i]),
                    float(velocity_ref[i]),
                    float(position[i]),
                    float(velocity[i]),
                )
            )
        return BankOutput(tuple(outputs), self._live.copy())


def checked_efforts(efforts: Sequence[float], limit: float) -> tuple[float, ...]:
    """``efforts`` (N·m) if all are finite and within ±``limit``, else raise :class:`CoreError`.

    The last check before a command leaves the controller.
    """
    values = tuple(float(e) for e in efforts)
    if not all(math.isfinite(e) and abs(e) <= limit for e in values):
        msg = f"efforts={list(values)!r}: must be finite and within ±{limit:g} N·m"
        raise CoreError(msg)
    return values


class DeadlineMonitor:
    """Counts the periods a periodic task skipped, from the times it ran.

    Slot k is due at t₀ + k·T (t₀: the first run). A run at time t serves slot
    round((t − t₀)/T); slots between two consecutive runs' slots were missed. A
    run whose slot was served already (a run early by more than T/2) counts as
    early. The lateness of each run is t − (t₀ + k·T).

    Parameters
    ----------
    period_s : float
        Nominal period T in s, > 0.

    """

    __slots__ = (
        "_last_slot",
        "_origin_ns",
        "_period_ns",
        "early",
        "max_lateness_s",
        "missed",
        "runs",
    )

    def __init__(self, period_s: float) -> None:
        self._period_ns = round(checks.positive("period_s", period_s) * 1e9)
        self._origin_ns: int | None = None
        self._last_slot = 0
        self.runs = 0
        """Runs counted."""
        self.missed = 0
        """Slots without a run."""
        self.early = 0
        """Runs more than T/2 ahead of their slot."""
        self.max_lateness_s = 0.0
        """Largest delay of a run after its slot's due time, s."""

    def tick(self, now_ns: int) -> int:
        """Record a run at ``now_ns``; the number of slots missed just before it."""
        self.runs += 1
        if self._origin_ns is None:
            self._origin_ns = now_ns
            return 0
        elapsed = now_ns - self._origin_ns
        slot = (elapsed + self._period_ns // 2) // self._period_ns
        if slot <= self._last_slot:
            self.early += 1
            return 0
        skipped = slot - self._last_slot - 1
        self._last_slot = slot
        self.missed += skipped
        lateness = (elapsed - slot * self._period_ns) / 1e9
        self.max_lateness_s = max(self.max_lateness_s, lateness)
        return skipped
