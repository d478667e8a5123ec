"""The one exception class of the tuning tools."""


class TuningError(ValueError):
    """A grid, target or gain passed to the tuning tools is outside what they admit.

    Subclasses :class:`ValueError`; the message names the parameter, the value
    and the allowed range (or, for an unreachable target, the nearest
    reachable value).
    """
