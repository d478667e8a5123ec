"""The one exception class of the bag package."""


class BagError(Exception):
    """A bag cannot be created, written, closed or read.

    The message names the bag (or topic) and what went wrong; on a failed write
    it also says how many messages reached the file and what stays readable.
    """
