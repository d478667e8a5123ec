"""The simulator's side of the lockstep handshake: which command belongs to which sample.

In lockstep the simulator publishes the state of sample k (stamped t_k = k·Ts)
and advances to k+1 only with the command computed from that state. The
controller answers every state message it receives exactly once: with a new
command for a new stamp, with its cached command (filters untouched) for a
stamp it has already answered, never for an older stamp. The simulator
re-publishes the state of sample k when no command came within the resend
timeout, so a lost best-effort message (either way) costs a timeout, never a
deadlock.

Which command answers sample k:

- stamped (``sensor_msgs/JointState`` commands): the one whose stamp is t_k,
  exactly, whatever was lost, late or repeated;
- counted (``std_msgs/Float64MultiArray``, no stamp): the first command that
  arrives after the state of sample k was published. This is exact unless an
  answer comes later than the resend timeout *and* the controller also answers
  the re-published state: the late second answer is then taken for sample
  k+1, which gets the command of sample k. For runs that must be reproducible
  to the bit under load, use the stamped form (``fracpd-bringup`` does).
"""

from __future__ import annotations

from fracpd_ros.core import checks


class LockstepGate:
    """Sample counter and command attribution of a lockstep simulator.

    Parameters
    ----------
    sample_time_s : float
        Ts in s, > 0; sample k is stamped k·Ts, rounded to whole nanoseconds.
    resend_timeout_s : float
        Wall-clock wait for a command before the state is re-published, s, > 0.
    clock_period_s : float
        Sim time between two ``/clock`` messages, s, >= 0 (0: every sample).

    """

    __slots__ = (
        "_clock_period_ns",
        "_last_clock_ns",
        "_sent_at_s",
        "resend_timeout_s",
        "resends_total",
        "sample",
        "sample_time_ns",
    )

    def __init__(
        self, sample_time_s: float, resend_timeout_s: float, clock_period_s: float = 0.0
    ) -> None:
        self.sample_time_ns = round(checks.positive("sample_time_s", sample_time_s) * 1e9)
        self.resend_timeout_s = checks.positive("resend_timeout_s", resend_timeout_s)
        self._clock_period_ns = round(checks.non_negative("clock_period_s", clock_period_s) * 1e9)
        self._last_clock_ns: int | None = None
        self.sample = 0
        """Index k of the sample waiting for its command."""
        self.resends_total = 0
        """States re-published over the run."""
        self._sent_at_s = 0.0

    @property
    def stamp_ns(self) -> int:
        """t_k of the current sample, ns."""
        return self.sample * self.sample_time_ns

    def clock_due(self) -> bool:
        """Whether ``/clock`` is to be published with the current sample (then it counts as sent).

        Sim-time nodes wake up for every ``/clock`` message; publishing one per
        ``clock_period_s`` instead of per sample saves them that work when they
        do not need the clock finer (the controller runs on the state stamps).
        """
        stamp = self.stamp_ns
        if self._last_clock_ns is not None and stamp - self._last_clock_ns < self._clock_period_ns:
            return False
        self._last_clock_ns = stamp
        return True

    def published(self, now_s: float) -> None:
        """The state of the current sample was published (first time) at ``now_s`` (wall, s)."""
        self._sent_at_s = now_s

    def resend_due(self, now_s: float) -> bool:
        """Whether the state should be re-published now (no command within the timeout)."""
        return now_s - self._sent_at_s >= self.resend_timeout_s

    def resent(self, now_s: float) -> None:
        """The state of the current sample was re-published at ``now_s``."""
        self.resends_total += 1
        self._sent_at_s = now_s

    def accepts_stamped(self, stamp_ns: int) -> bool:
        """Whether a stamped command answers the current sample."""
        return stamp_ns == self.stamp_ns

    def advance(self) -> None:
        """The command for the current sample was applied: move on to the next sample."""
        self.sample += 1
