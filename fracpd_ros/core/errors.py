"""The one exception class of the numerical core."""


class CoreError(ValueError):
    """A value passed to the core is outside what the model admits.

    Subclasses :class:`ValueError` so callers that only know the standard
    library still catch it; the message names the parameter, the value and
    the allowed range (``name=value: what is allowed``).
    """

    @property
    def reason(self) -> str:
        """What is allowed: the message without the ``name=value: `` it starts with."""
        text = str(self)
        _, separator, reason = text.partition(": ")
        return reason if separator else text
