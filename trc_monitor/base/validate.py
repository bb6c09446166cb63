"""The shared argument validator: every message names the bad value."""
from __future__ import annotations

import math
import operator
import re
from collections.abc import Iterable
from typing import TYPE_CHECKING

from trc_monitor.base.errors import InputError

if TYPE_CHECKING:                    # numpy is imported where it is used: `trc catalog` needs none
    import numpy as np
    from numpy.typing import ArrayLike, NDArray


def positive(name: str, value: float) -> float:
    """Return ``value`` as a float if it is finite and > 0, else raise :class:`InputError`."""
    try:
        v = float(value)
    except (TypeError, ValueError) as err:
        raise InputError(f'{name}={value!r} must be a number') from err
    if not math.isfinite(v):
        raise InputError(f'{name}={value!r} must be finite and > 0')
    if v <= 0.0:
        raise InputError(f'{name}={value!r} must be > 0')
    return v


def non_negative(name: str, value: float) -> float:
    """Return ``value`` as a float if it is finite and >= 0."""
    try:
        v = float(value)
    except (TypeError, ValueError) as err:
        raise InputError(f'{name}={value!r} must be a number') from err
    if not math.isfinite(v):
        raise InputError(f'{name}={value!r} must be finite and >= 0')
    if v < 0.0:
        raise InputError(f'{name}={value!r} must be >= 0')
    return v


def at_least(name: str, value: float, minimum: float, unit: str = '') -> float:
    """Return ``value`` if it is finite and >= ``minimum``."""
    v = positive(name, value) if minimum > 0 else non_negative(name, value)
    if v < minimum:
        raise InputError(f'{name}={value!r} must be >= {minimum:g}{unit}')
    return v


def count(name: str, value: int, minimum: int = 1) -> int:
    """Return ``value`` if it is an integer (not a bool, not a float) >= ``minimum``."""
    if isinstance(value, bool):
        raise InputError(f'{name}={value!r} must be an integer >= {minimum}')
    try:
        v = operator.index(value)
    except TypeError as err:
        raise InputError(f'{name}={value!r} must be an integer >= {minimum}') from err
    if v < minimum:
        raise InputError(f'{name}={value!r} must be an integer >= {minimum}')
    return v


def choice(name: str, value: str, options: Iterable[str]) -> str:
    """Return ``value`` if it is one of ``options``."""
    opts = tuple(options)
    if value not in opts:
        raise InputError(f'{name}={value!r} must be one of {", ".join(map(repr, opts))}')
    return value


def finite(name: str, value: float) -> float:
    """Return ``value`` as a float if it is a finite number, else raise :class:`InputError`."""
    try:
        v = float(value)
    except (TypeError, ValueError) as err:
        raise InputError(f'{name}={value!r} must be a number') from err
    if not math.isfinite(v):
        raise InputError(f'{name}={value!r} is not finite')
    return v


def finite_array(name: str, x: ArrayLike) -> NDArray[np.float64]:
    """Return ``x`` as a float64 array; raise naming the first NaN or inf and its index."""
    import numpy as np
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise InputError(f'{name} must be numeric: {err}') from err
    if a.size and not np.all(np.isfinite(a)):
        bad = np.flatnonzero(~np.isfinite(a.reshape(-1)))[0]
        idx = np.unravel_index(bad, a.shape)
        where = idx[0] if a.ndim == 1 else idx
        raise InputError(f'{name}[{where}]={float(a.reshape(-1)[bad])!r} is not finite')
    return a


def band(name: str, value: tuple[float, float], fs: float) -> tuple[float, float]:
    """Validate a (low, high) frequency band against the sample rate ``fs``."""
    lo, hi = (float(v) for v in value)
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo < 0 or hi <= lo:
        raise InputError(f'{name}={value!r} must satisfy 0 <= low < high')
    if hi > fs / 2.0 + 1e-9:
        raise InputError(f'{name}={value!r}: the high edge exceeds the Nyquist frequency '
                         f'fs/2={fs / 2:g} Hz')
    return lo, hi


def within(name: str, value: float, lo: float, hi: float, unit: str = '') -> float:
    """Return ``value`` as a float if it is finite and in ``[lo, hi]``; the message names both."""
    try:
        v = float(value)
    except (TypeError, ValueError) as err:
        raise InputError(f'{name}={value!r} must be a number') from err
    if not (math.isfinite(v) and lo <= v <= hi):
        raise InputError(f'{name}={value!r} must be in [{lo:g}, {hi:g}]{unit}')
    return v


_NAME = re.compile(r'[A-Za-z0-9][A-Za-z0-9_.+-]{0,127}')


def safe_name(name: str, value: object) -> str:
    """Return ``value`` if it can become one path component: letters, digits, ``_.+-``, not
    starting with a dot, at most 128 characters (so no ``/``, ``..`` or an absolute path)."""
    if not isinstance(value, str) or not _NAME.fullmatch(value):
        raise InputError(f'{name}={value!r} must be a plain name (letters, digits, _ . + -, '
                         'not starting with . or -, at most 128 characters)')
    return value
