"""Sensor axes to track axes: a mounted IMU in any orientation, with gravity removed.

An axis is written ``'+z'``, ``'-x'`` and so on: the sensor axis, and the sign that turns it into
the track axis (vertical up, lateral to the left). An accelerometer at rest reads +g along the
upward axis (specific force), so ``gravity_mps2`` is subtracted from the mapped vertical axis.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from trc_monitor.base.enums import Axis, LateralAxis
from trc_monitor.base.errors import InputError
from trc_monitor.base.validate import non_negative

AXES = ('x', 'y', 'z')
STANDARD_GRAVITY_MPS2 = 9.80665   # CGPM 1901


def parse_axis(name: str, spec: str) -> tuple[int, float]:
    """``'+z'`` -> (2, +1.0); ``'-x'`` -> (0, -1.0)."""
    s = spec.strip().lower()
    if len(s) == 2 and s[0] in '+-' and s[1] in AXES:
        return AXES.index(s[1]), (1.0 if s[0] == '+' else -1.0)
    raise InputError(f'{name}={spec!r} must be a signed sensor axis: +x, -x, +y, -y, +z or -z')


@lru_cache(maxsize=64)
def _indices(vertical: str, lateral: str) -> tuple[tuple[int, float], tuple[int, float] | None]:
    """The parsed vertical and lateral axes ('' for none), as :func:`parse_axis` gives them."""
    return (parse_axis('vertical_axis', vertical),
            parse_axis('lateral_axis', lateral) if lateral else None)


@dataclass(frozen=True, kw_only=True)
class AxisMap:
    """Which signed sensor axis is track-vertical (up) and which is lateral (or none)."""

    vertical: Axis = '+z'
    lateral: LateralAxis = '+y'          # '' or 'none' disables the lateral index
    gravity_mps2: float = STANDARD_GRAVITY_MPS2

    def __post_init__(self) -> None:
        v = parse_axis('vertical_axis', self.vertical)
        if self.lateral_enabled:
            lat = parse_axis('lateral_axis', self.lateral)
            if lat[0] == v[0]:
                raise InputError(f'lateral_axis={self.lateral!r} must differ from '
                                 f'vertical_axis={self.vertical!r}')
        non_negative('gravity_mps2', self.gravity_mps2)

    @property
    def lateral_enabled(self) -> bool:
        """True when a lateral axis is mapped (not ``'none'``)."""
        return self.lateral.strip().lower() not in ('', 'none')

    def apply(self, acc: NDArray[np.float64]) -> tuple[NDArray[np.float64],
                                                       NDArray[np.float64] | None]:
        """(vertical without gravity, lateral or None) from an (n, 3) array of sensor axes."""
        a = np.asarray(acc, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] != 3:
            raise InputError(f'acceleration must have shape (n, 3), got {a.shape}')
        iv, sv = parse_axis('vertical_axis', self.vertical)
        vertical = sv * a[:, iv] - self.gravity_mps2
        if not self.lateral_enabled:
            return vertical, None
        il, sl = parse_axis('lateral_axis', self.lateral)
        return vertical, sl * a[:, il]

    def rows(self, acc: NDArray[np.float64]) -> NDArray[np.float64]:
        """The track axes as rows from an (n, 3) array of sensor axes: (3, n) vertical
        without gravity, lateral and longitudinal, or (1, n) vertical without a lateral axis.

        The same numbers as :meth:`apply` and :meth:`longitudinal`, in one array.
        """
        a = np.asarray(acc, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] != 3:
            raise InputError(f'acceleration must have shape (n, 3), got {a.shape}')
        (iv, sv), lat = _indices(self.vertical, self.lateral if self.lateral_enabled else '')
        out = np.empty((1 if lat is None else 3, a.shape[0]))
        np.multiply(a[:, iv], sv, out=out[0])
        out[0] -= self.gravity_mps2
        if lat is not None:
            il, sl = lat
            np.multiply(a[:, il], sl, out=out[1])
            out[2] = a[:, ({0, 1, 2} - {iv, il}).pop()]
        return out

    def longitudinal(self, acc: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """The third sensor axis (neither vertical nor lateral), or None without a lateral.

        Its sign is not fixed by the mapping; it enters only RMS values (EN 12299 C_cx).
        """
        if not self.lateral_enabled:
            return None
        used = {parse_axis('vertical_axis', self.vertical)[0],
                parse_axis('lateral_axis', self.lateral)[0]}
        return np.asarray(acc, dtype=np.float64)[:, ({0, 1, 2} - used).pop()]
