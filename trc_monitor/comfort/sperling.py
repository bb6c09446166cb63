"""Sperling's ride index W_z from one record (paper eq. 7).

``W_z = 4.42 * a_w,rms^0.3`` with ``a_w,rms`` the RMS of the B(f)-weighted acceleration in m/s^2.
The constant is ``(100 sqrt 2)^0.3 = 4.417``: it turns an RMS in m/s^2 into Sperling's peak value
in cm/s^2, so that one sine reproduces the classical ``0.896 (b^3 F/f)^0.1`` where the two agree.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trc_monitor.base.enums import Detrend, Direction
from trc_monitor.base.errors import InputError
from trc_monitor.base.validate import at_least, choice, finite_array, positive
from trc_monitor.comfort.spectral import (
    DETRENDS,
    SPERLING_BAND_HZ,
    sperling_weighting,
    weighted_mean_squares,
)
from trc_monitor.comfort.weighting import DIRECTIONS

WZ_COEFFICIENT = 4.42
WZ_EXPONENT = 0.3
MIN_FS_HZ = 2.0 * SPERLING_BAND_HZ[1]
"""The band reaches 30 Hz, so the Nyquist frequency must: fs >= 60 Hz."""
MIN_WINDOW_S = 1.0 / SPERLING_BAND_HZ[0]
"""One period of the lowest band frequency (0.5 Hz): the shortest window that resolves it."""


def wz_from_rms(a_w_rms_mps2: ArrayLike) -> NDArray[np.float64] | float:
    """``W_z = 4.42 a^0.3`` (paper eq. 7), ``a`` the weighted RMS in m/s^2."""
    a = np.asarray(a_w_rms_mps2, dtype=np.float64)
    out = WZ_COEFFICIENT * np.power(a, WZ_EXPONENT)
    return float(out) if out.ndim == 0 else out


def check_rate_and_length(fs: float, n: int, *, min_window_s: float = MIN_WINDOW_S) -> float:
    """Validate a sample rate (>= 60 Hz) and that ``n`` samples span ``min_window_s``."""
    fs = positive('fs', fs)
    if fs < MIN_FS_HZ:
        raise InputError(f'{fs=:g} Hz must be >= {MIN_FS_HZ:g} Hz: the Sperling band reaches '
                         f'{SPERLING_BAND_HZ[1]:g} Hz')
    need = int(np.ceil(min_window_s * fs - 1e-9))
    if n < need:
        raise InputError(f'{n} samples at fs={fs:g} Hz span {n / fs:.3g} s; need >= {need} '
                         f'samples ({min_window_s:g} s)')
    return fs


def sperling_wz(
    x: ArrayLike,
    fs: float,
    *,
    axis: int = -1,
    direction: Direction = 'vertical',
    detrend: Detrend = 'linear',
    min_window_s: float = MIN_WINDOW_S,
) -> NDArray[np.float64] | float:
    """Sperling ride index of uniformly sampled carbody acceleration.

    Parameters
    ----------
    x : array_like
        Acceleration in m/s^2. Gravity and any constant bias may be present: they are removed
        with the mean (or the linear trend).
    fs : float
        Sample rate in Hz, >= 60.
    axis : int
        The time axis; other axes are independent records.
    direction : {'vertical', 'lateral'}
        Which B(f) curve (lateral = 1.25 x vertical).
    detrend : {'linear', 'constant'}
        Remove the least-squares line (default; takes out a slow bias drift too), or only the
        mean. The mean never counts: every weighting is zero at DC.
    min_window_s : float
        The shortest accepted record, default 2 s (one period of 0.5 Hz).

    Returns
    -------
    float or ndarray
        W_z (dimensionless), by the RMS form of paper eq. 7.
    """
    choice('direction', direction, DIRECTIONS)
    choice('detrend', detrend, DETRENDS)
    at_least('min_window_s', min_window_s, MIN_WINDOW_S, ' s')
    a = np.moveaxis(finite_array('x', x), axis, -1)
    fs = check_rate_and_length(fs, a.shape[-1], min_window_s=min_window_s)
    ms = weighted_mean_squares(np.ascontiguousarray(a), fs, (sperling_weighting(direction),),
                               detrend_kind=detrend)
    return wz_from_rms(np.sqrt(ms[..., 0]))


def classical_wz_sine(peak_cm_s2: float, f_hz: float, *,
                      direction: Direction = 'vertical') -> float:
    """Sperling's classical form for one sinusoid, ``0.896 (b^3 F(f) / f)^0.1``.

    ``b`` is the peak in cm/s^2. F(f) (Garg & Dukkipati): vertical ``0.325 f^2`` (0.5-5.9 Hz),
    ``400/f^2`` (5.9-20 Hz), 1 above; lateral ``0.8 f^2`` (0.5-5.4 Hz), ``650/f^2`` (5.4-26 Hz),
    1 above. Used as an independent cross-check of the B(f) form.
    """
    choice('direction', direction, DIRECTIONS)
    b = positive('peak_cm_s2', peak_cm_s2)
    f = positive('f_hz', f_hz)
    if direction == 'vertical':
        ff = 0.325 * f * f if f < 5.9 else (400.0 / (f * f) if f < 20.0 else 1.0)
    else:
        ff = 0.8 * f * f if f < 5.4 else (650.0 / (f * f) if f < 26.0 else 1.0)
    return float(0.896 * (b ** 3 * ff / f) ** 0.1)
