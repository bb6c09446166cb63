"""Frequency weightings: Sperling's B(f) and the ISO 2631-1 / EN 12299 curves Wb, Wd, Wk.

All functions return the *magnitude* of the weighting at frequencies ``f_hz`` (Hz). They are
applied in the frequency domain (see :mod:`trc_monitor.comfort.spectral`), so no digital filter
design and no bilinear-transform warping near Nyquist is involved.

Sources
-------
* Sperling B(f): Esveld, *Modern Railway Track*; Kumar et al. (2017); the paper (Sadeghi et al.)
  §2, Figure 2. Lateral ``B_h = 1.25 B_v``.
* Wb, Wd, Wk: the analog transfer functions of ISO 2631-1:1997 Annex A / ISO 8041-1, with the
  parameters listed in ``docs/comfort-core.md``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import get_args

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trc_monitor.base.enums import Direction
from trc_monitor.base.validate import choice

DIRECTIONS: tuple[Direction, ...] = get_args(Direction)


def sperling_b(f_hz: ArrayLike, *, direction: Direction = 'vertical') -> NDArray[np.float64]:
    """Sperling's frequency weighting B(f).

    ``B_v(f) = 0.588 sqrt((1.911 f^2 + (0.25 f^2)^2)
    / ((1 - 0.277 f^2)^2 + (1.563 f - 0.0368 f^3)^2))`` and ``B_h(f) = 1.25 B_v(f)``.

    Parameters
    ----------
    f_hz : array_like
        Frequencies in Hz (>= 0).
    direction : {'vertical', 'lateral'}
        Which of the two curves.

    Returns
    -------
    ndarray
        The weighting magnitude, dimensionless. ``B(0) = 0``.
    """
    choice('direction', direction, DIRECTIONS)
    f = np.asarray(f_hz, dtype=np.float64)
    f2 = f * f
    num = 1.911 * f2 + (0.25 * f2) ** 2
    den = (1.0 - 0.277 * f2) ** 2 + (1.563 * f - 0.0368 * f2 * f) ** 2
    b = 0.588 * np.sqrt(num / den)
    return b * 1.25 if direction == 'lateral' else b


@dataclass(frozen=True, kw_only=True)
class IsoCurve:
    """Parameters of one ISO 2631-1 weighting (frequencies in Hz; ``None`` = stage absent)."""

    name: str
    f1_hz: float = 0.4
    f2_hz: float = 100.0
    f3_hz: float | None = None
    f4_hz: float | None = None
    q4: float | None = None
    f5_hz: float | None = None
    q5: float | None = None
    f6_hz: float | None = None
    q6: float | None = None
    gain: float = 1.0


ISO_CURVES = {
    'Wb': IsoCurve(name='Wb', f3_hz=16.0, f4_hz=16.0, q4=0.55, f5_hz=2.5, q5=0.9, f6_hz=4.0,
                   q6=0.95, gain=1.024),
    'Wd': IsoCurve(name='Wd', f3_hz=2.0, f4_hz=2.0, q4=0.63),
    'Wk': IsoCurve(name='Wk', f3_hz=12.5, f4_hz=12.5, q4=0.63, f5_hz=2.37, q5=0.91, f6_hz=3.35,
                   q6=0.91),
}


def iso_weighting(f_hz: ArrayLike, *, curve: str = 'Wk') -> NDArray[np.float64]:
    """Magnitude of an ISO 2631-1 frequency weighting ``|H(j 2 pi f)|``.

    ``H = K * H_h * H_l * H_t * H_s`` with the band-limiting high-pass ``H_h`` (f1, Q=1/sqrt 2),
    low-pass ``H_l`` (f2, Q=1/sqrt 2), the acceleration-velocity transition
    ``H_t = (1 + s/w3) / (1 + s/(Q4 w4) + s^2/w4^2)`` and the upward step
    ``H_s = (s^2 + s w5/Q5 + w5^2) / (s^2 + s w6/Q6 + w6^2)``. The step has gain ``(w5/w6)^2``
    at low frequency and 1 at high frequency: that is what the ISO 2631-1 Table 3 factors show
    (Wk = 0.482 at 1 Hz), and it is checked against them in the tests.

    Parameters
    ----------
    f_hz : array_like
        Frequencies in Hz.
    curve : {'Wb', 'Wd', 'Wk'}
        Wb: EN 12299 vertical; Wd: horizontal (EN 12299 and ISO 2631-1); Wk: ISO 2631-1 vertical.
    """
    choice('curve', curve, ISO_CURVES)
    c = ISO_CURVES[curve]
    s = 2j * math.pi * np.asarray(f_hz, dtype=np.float64)
    q1 = 1.0 / math.sqrt(2.0)
    w1, w2 = 2 * math.pi * c.f1_hz, 2 * math.pi * c.f2_hz
    h = s * s / (s * s + w1 * s / q1 + w1 * w1)
    h = h * (w2 * w2 / (s * s + w2 * s / q1 + w2 * w2))
    if c.f3_hz is not None and c.f4_hz is not None and c.q4 is not None:
        w3, w4 = 2 * math.pi * c.f3_hz, 2 * math.pi * c.f4_hz
        h = h * (1 + s / w3) / (1 + s / (c.q4 * w4) + (s / w4) ** 2)
    if c.f5_hz is not None and c.f6_hz is not None and c.q5 is not None and c.q6 is not None:
        w5, w6 = 2 * math.pi * c.f5_hz, 2 * math.pi * c.f6_hz
        h = h * (s * s + w5 * s / c.q5 + w5 * w5) / (s * s + w6 * s / c.q6 + w6 * w6)
    return np.asarray(c.gain * np.abs(h), dtype=np.float64)
