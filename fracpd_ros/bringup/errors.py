"""The one exception class of fracpd-bringup."""


class BringupError(RuntimeError):
    """A run could not be completed; the message says which node and why."""
