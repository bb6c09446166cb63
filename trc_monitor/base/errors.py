"""The one error hierarchy of trc_monitor.

Every error the package raises on purpose derives from :class:`TrcError`, so a CLI command or a
node can catch one class, print ``error: ...`` and return an exit code. Lower-level errors are
chained with ``raise ... from err`` so that nothing of the cause is lost.
"""


class TrcError(Exception):
    """Base class of every deliberate trc_monitor error."""


class InputError(TrcError, ValueError):
    """A value, an argument or a data file that cannot be used as given."""


class CatalogError(TrcError):
    """A catalog file (vehicles, tracks, lines) that does not validate."""


class BagError(TrcError):
    """A rosbag2 recording that cannot be read as asked."""
