"""Diagnostics of a node as counters and conditions, summarised once per reporting period.

ROS-free: a node counts events (rejected inputs, missed deadlines, ...) and
sets standing conditions (stale feedback, ...) here, and turns
:meth:`Health.report` into a ``diagnostic_msgs/DiagnosticStatus``.
"""

from __future__ import annotations

from enum import IntEnum
from typing import TYPE_CHECKING, NamedTuple

if TYPE_CHECKING:
    from collections.abc import Mapping


class Severity(IntEnum):
    """Diagnostic level (the values of diagnostic_msgs/DiagnosticStatus)."""

    OK = 0
    WARN = 1
    ERROR = 2


class HealthReport(NamedTuple):
    """One diagnostic status: level, one-line message, and key/value details."""

    level: Severity
    message: str
    values: tuple[tuple[str, str], ...]


class Health:
    """Event counters and standing conditions summarised once per reporting period.

    A counter that increased since the previous :meth:`report` raises the level
    to its severity for that report; an active condition (e.g. stale feedback)
    raises it for as long as it lasts. Totals are reported every time.

    Parameters
    ----------
    severities : mapping of str to Severity
        The counters and the level each one's increase means.

    """

    __slots__ = ("_conditions", "_reasons", "_reported", "_severities", "totals")

    def __init__(self, severities: Mapping[str, Severity]) -> None:
        self._severities = dict(severities)
        self.totals = dict.fromkeys(self._severities, 0)
        """Counts since start-up."""
        self._reported = dict(self.totals)
        self._reasons: dict[str, str] = {}
        self._conditions: dict[str, tuple[Severity, str]] = {}

    def count(self, name: str, reason: str = "", amount: int = 1) -> None:
        """Add ``amount`` events to counter ``name``; ``reason`` is kept as its last cause."""
        self.totals[name] += amount
        if reason:
            self._reasons[name] = reason

    def condition(self, name: str, severity: Severity, text: str = "") -> None:
        """Set a standing condition (an empty ``text`` clears it)."""
        if text:
            self._conditions[name] = (severity, text)
        else:
            self._conditions.pop(name, None)

    def report(self) -> HealthReport:
        """The level and message for this period; starts the next period."""
        level = Severity.OK
        parts = []
        for severity, text in self._conditions.values():
            level = max(level, severity)
            parts.append(text)
        for name, total in self.totals.items():
            new = total - self._reported[name]
            if new > 0 and self._severities[name] > Severity.OK:
                level = max(level, self._severities[name])
                reason = self._reasons.get(name)
                parts.append(f"{new} {name.replace('_', ' ')}" + (f" ({reason})" if reason else ""))
        self._reported = dict(self.totals)
        values = tuple((name, str(total)) for name, total in self.totals.items()) + tuple(
            (f"last {name.replace('_', ' ')}", reason) for name, reason in self._reasons.items()
        )
        return HealthReport(level, "; ".join(parts) or "ok", values)
