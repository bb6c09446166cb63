"""A stretch of track by chainage: what a line segment is to the comfort core."""
from __future__ import annotations

from dataclasses import dataclass

from trc_monitor.base.errors import InputError
from trc_monitor.base.validate import finite


@dataclass(frozen=True, kw_only=True)
class Interval:
    """A stretch of track ``[start_m, end_m)`` in chainage metres.

    Parameters
    ----------
    segment_id : str
        The name of the stretch (a line segment's id).
    start_m, end_m : float
        Finite chainages with ``end_m > start_m`` [m]; the start is inside, the end is not.
    """

    segment_id: str
    start_m: float
    end_m: float

    def __post_init__(self) -> None:
        finite('start_m', self.start_m)
        finite('end_m', self.end_m)
        if not self.end_m > self.start_m:
            raise InputError(f'segment {self.segment_id!r}: end_m={self.end_m!r} must be > '
                             f'start_m={self.start_m!r}')
