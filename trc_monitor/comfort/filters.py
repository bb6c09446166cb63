"""Time-domain weighting filters Wb, Wc, Wd, Wk and Sperling's B(f), as second-order sections.

The analog definitions are those of ISO 2631-1:1997 Annex A / ISO 8041-1 (Table of weighting
parameters: band limiting high-pass f1 and low-pass f2 with Q = 1/sqrt 2, the a-v transition
f3, f4, Q4, the upward step f5, Q5, f6, Q6 and the gain K; the values are in
:data:`trc_monitor.comfort.weighting.ISO_CURVES`) and, for Sperling, the closed form of B(f)
(Esveld) realised as the rational function ``0.588 p (1.3824 + 0.25 p) / (1 + 1.563 p + 0.277 p^2
+ 0.0368 p^3)`` with ``p = s / 2 pi`` (``|.|`` at ``s = j 2 pi f`` is B_v(f) exactly).

Discretisation (justified, with the measured errors, in ``docs/comfort-core.md``):

* the band-limiting high-pass (f1 = 0.4 Hz) by the bilinear transform pre-warped at f1: its
  double zero stays exactly at z = 1, so gravity and any constant bias give exactly zero;
* every other section by **matched poles** (``z = exp(s_p / fs)``, the exact pole positions)
  and a numerator fitted by linear least squares to the analog magnitude on a log grid from
  0.05 Hz to fs/2 (the squared magnitude of a biquad numerator is linear in three parameters),
  refined jointly over the cascade. This removes the bilinear transform's frequency warping near
  Nyquist, which at 60 Hz puts Wd several dB low above 10 Hz.

The filters accept any rate ``fs >= 60 Hz`` (:data:`MIN_FS_HZ`, as for the FFT W_z). They run
through :mod:`trc_monitor.comfort.iir` (numpy only; :func:`initial_state` gives ``sosfilt``'s
``zi`` layout, :class:`WeightingFilter` keeps iir's balanced state), so nothing here imports
:mod:`scipy.signal` (0.7-1 s of start-up).
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trc_monitor.base.errors import InputError
from trc_monitor.base.validate import at_least, choice, finite_array
from trc_monitor.comfort import iir
from trc_monitor.comfort.weighting import ISO_CURVES, IsoCurve

MIN_FS_HZ = 60.0
"""The lowest rate accepted (the Sperling band reaches 30 Hz; the same bound as the FFT W_z)."""
CURVES = ('Wb', 'Wc', 'Wd', 'Wk', 'sperling_vertical', 'sperling_lateral')
INITIALS = ('steady', 'rest')

_WC = IsoCurve(name='Wc', f3_hz=8.0, f4_hz=8.0, q4=0.63)
"""Wc (EN 12299 backrest, x): ISO 8041-1 parameters f3 = f4 = 8 Hz, Q4 = 0.63, no step, K = 1."""
_FIT_F_LOW_HZ = 0.05
_FIT_POINTS = 400
_FIT_PASSES = 6
_Poly = NDArray[np.float64]


def _iso_sections(c: IsoCurve) -> tuple[list[tuple[_Poly, _Poly]], float]:
    """Analog sections ``(b(s), a(s))`` (highest power first) of one ISO curve, and its gain."""
    q1 = 1.0 / math.sqrt(2.0)
    w1, w2 = 2 * math.pi * c.f1_hz, 2 * math.pi * c.f2_hz
    secs = [(np.array([1.0, 0.0, 0.0]), np.array([1.0, w1 / q1, w1 * w1])),
            (np.array([w2 * w2]), np.array([1.0, w2 / q1, w2 * w2]))]
    if c.f3_hz is not None and c.f4_hz is not None and c.q4 is not None:
        w3, w4 = 2 * math.pi * c.f3_hz, 2 * math.pi * c.f4_hz
        secs.append((np.array([w4 * w4 / w3, w4 * w4]), np.array([1.0, w4 / c.q4, w4 * w4])))
    if c.f5_hz is not None and c.f6_hz is not None and c.q5 is not None and c.q6 is not None:
        w5, w6 = 2 * math.pi * c.f5_hz, 2 * math.pi * c.f6_hz
        secs.append((np.array([1.0, w5 / c.q5, w5 * w5]), np.array([1.0, w6 / c.q6, w6 * w6])))
    return secs, c.gain


def _sperling_sections(scale: float) -> tuple[list[tuple[_Poly, _Poly]], float]:
    """B(f) as H(s): numerator ``p (1.3824 + 0.25 p)``, cubic denominator, ``p = s/(2 pi)``."""
    tp = 2 * math.pi
    # 1.911 = 1.3824^2 to 4 digits: |N(j f)|^2 = 1.911 f^2 + (0.25 f^2)^2 exactly with sqrt
    num = np.array([0.25 / tp ** 2, math.sqrt(1.911) / tp, 0.0])
    den = np.array([0.0368 / tp ** 3, 0.277 / tp ** 2, 1.563 / tp, 1.0])
    poles = np.roots(den)
    real = poles[np.abs(poles.imag) < 1e-9 * np.abs(poles)].real
    pair = poles[poles.imag > 0]
    if real.size != 1 or pair.size != 1:
        raise RuntimeError(f'unexpected B(f) poles {poles!r}')
    # split: s (s + z) / (pair)  and  1 / (s - p_real), gains gathered in the constant
    quad = np.real(np.poly([pair[0], pair[0].conjugate()]))
    lead = num[0] / den[0]
    secs = [(num / num[0], quad), (np.array([1.0]), np.array([1.0, -real[0]]))]
    return secs, 0.588 * scale * lead


def analog_sections(curve: str) -> tuple[list[tuple[_Poly, _Poly]], float]:
    """The analog sections ``[(b(s), a(s)), ...]`` and gain of one weighting (for checks)."""
    choice('curve', curve, CURVES)
    if curve == 'sperling_vertical':
        return _sperling_sections(1.0)
    if curve == 'sperling_lateral':
        return _sperling_sections(1.25)
    return _iso_sections(_WC if curve == 'Wc' else ISO_CURVES[curve])


def analog_response(curve: str, f_hz: ArrayLike) -> NDArray[np.complex128]:
    """The analog (continuous) frequency response ``H(j 2 pi f)`` of one weighting."""
    secs, gain = analog_sections(curve)
    s = 2j * math.pi * np.asarray(f_hz, dtype=np.float64)
    h = np.full(s.shape, gain, dtype=np.complex128)
    for b, a in secs:
        h *= np.polyval(b, s) / np.polyval(a, s)
    return h


def _phi(w: NDArray[np.float64]) -> NDArray[np.float64]:
    """Basis of a biquad's squared magnitude: ``|b0 + b1 z^-1 + b2 z^-2|^2 = B . phi``."""
    p1 = np.sin(w / 2.0) ** 2
    p0 = 1.0 - p1
    return np.stack([p0, p1, 4.0 * p0 * p1], axis=-1)


def _power_coeffs(c: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(B0, B1, B2)`` of the polynomial ``c0 + c1 z^-1 + c2 z^-2``."""
    return np.array([(c[0] + c[1] + c[2]) ** 2, (c[0] - c[1] + c[2]) ** 2, -4.0 * c[0] * c[2]])


def _numerator_from_power(bp: NDArray[np.float64], zero_at_dc: bool) -> NDArray[np.float64]:
    """A real numerator ``(b0, b1, b2)`` whose squared magnitude has coefficients ``bp``."""
    s0 = 0.0 if zero_at_dc else math.sqrt(max(float(bp[0]), 0.0))
    s1 = math.sqrt(max(float(bp[1]), 0.0))
    w = 0.5 * (s0 + s1)
    disc = max(w * w + float(bp[2]), 0.0)
    b0 = 0.5 * (w + math.sqrt(disc))
    return np.array([b0, 0.5 * (s0 - s1), w - b0])


def bilinear_biquad(b: _Poly, a: _Poly, k: float) -> tuple[_Poly, _Poly]:
    """Bilinear transform ``s = k (1 - 1/z) / (1 + 1/z)`` of an analog section of order <= 2.

    ``b``, ``a``: polynomials in s, highest power first; ``k`` = 2 fs, or ``w0 / tan(w0 / 2 fs)``
    to pre-warp at w0. A term ``p s^j`` of order 2 becomes ``p k^j (1 - 1/z)^j (1 + 1/z)^(2 - j)``,
    so ``p2 s^2 + p1 s + p0`` gives, in powers of 1/z,
    ``[p2 k^2 + p1 k + p0, 2 (p0 - p2 k^2), p2 k^2 - p1 k + p0]``.
    """
    def z_poly(p: _Poly) -> _Poly:
        p2, p1, p0 = np.concatenate([np.zeros(3 - len(p)), p])
        return np.array([p2 * k * k + p1 * k + p0, 2.0 * (p0 - p2 * k * k),
                         p2 * k * k - p1 * k + p0])
    return z_poly(np.asarray(b, float)), z_poly(np.asarray(a, float))


def _matched_denominator(a: _Poly, fs: float) -> NDArray[np.float64]:
    zd = np.exp(np.roots(a) / fs)
    ad = np.real(np.poly(zd))
    return np.concatenate([ad, np.zeros(3 - ad.size)])


@lru_cache(maxsize=64)
def weighting_sos(curve: str, fs: float) -> NDArray[np.float64]:
    """Second-order sections of one weighting at sample rate ``fs`` (read-only, cached).

    Parameters
    ----------
    curve : {'Wb', 'Wc', 'Wd', 'Wk', 'sperling_vertical', 'sperling_lateral'}
        Wb: EN 12299 / ISO 2631-4 vertical; Wc: EN 12299 backrest; Wd: horizontal; Wk: ISO
        2631-1 vertical; Sperling's B(f) (lateral = 1.25 x vertical).
    fs : float
        Sample rate in Hz, >= 60.

    Returns
    -------
    ndarray, shape (n_sections, 6)
        In :func:`scipy.signal.sosfilt` layout; the gain is in the first section.
    """
    choice('curve', curve, CURVES)
    fs = at_least('fs', fs, MIN_FS_HZ, ' Hz')
    secs, gain = analog_sections(curve)
    f = np.concatenate([[0.0], np.geomspace(_FIT_F_LOW_HZ, fs / 2.0, _FIT_POINTS)])
    basis = _phi(2 * math.pi * f / fs)
    sos = np.zeros((len(secs), 6))
    fitted: list[int] = []
    zero_dc: dict[int, bool] = {}
    for i, (b, a) in enumerate(secs):
        if b.size == 3 and b[1] == 0.0 and b[2] == 0.0 and a.size == 3:  # the s^2 high-pass
            w0 = math.sqrt(a[2])
            k = w0 / math.tan(w0 / (2.0 * fs))
            bz, az = bilinear_biquad(b, a, k)
            sos[i] = np.concatenate([bz, az]) / az[0]
            continue
        sos[i, 3:] = _matched_denominator(a, fs)
        zero_dc[i] = bool(b[-1] == 0.0)
        h2 = np.abs(np.polyval(b, 2j * math.pi * f) / np.polyval(a, 2j * math.pi * f)) ** 2
        ok = h2 > 1e-12 * h2.max()
        bp = np.linalg.lstsq(_fit_rows(basis[ok], h2[ok], sos[i, 3:], zero_dc[i]),
                             np.ones(int(ok.sum())), rcond=None)[0]
        sos[i, :3] = _numerator_from_power(_expand(bp, zero_dc[i]), zero_dc[i])
        fitted.append(i)
    total2 = np.abs(analog_response(curve, f) / gain) ** 2
    keep = total2 > 1e-12 * total2.max()
    for _ in range(_FIT_PASSES):
        for i in fitted:
            other = np.ones(f.size)
            for j in range(len(secs)):
                if j != i:
                    other *= _sos_power(sos[j], basis)
            rows = _fit_rows(basis[keep], total2[keep] / other[keep], sos[i, 3:], zero_dc[i])
            bp = np.linalg.lstsq(rows, np.ones(int(keep.sum())), rcond=None)[0]
            sos[i, :3] = _numerator_from_power(_expand(bp, zero_dc[i]), zero_dc[i])
    sos[0, :3] *= gain
    sos.setflags(write=False)
    return sos


def _fit_rows(basis: NDArray[np.float64], target2: NDArray[np.float64],
              den: NDArray[np.float64], zero_at_dc: bool) -> NDArray[np.float64]:
    """Rows of the linear least-squares problem ``(B . phi) / (A . phi) / target = 1``."""
    rows = basis / (target2 * (basis @ _power_coeffs(den)))[:, None]
    return rows[:, 1:] if zero_at_dc else rows


def _expand(bp: NDArray[np.floating], zero_at_dc: bool) -> NDArray[np.float64]:
    return np.asarray(np.concatenate([[0.0], bp]) if zero_at_dc else bp, dtype=np.float64)


def _sos_power(sec: NDArray[np.float64], basis: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.asarray((basis @ _power_coeffs(sec[:3])) / (basis @ _power_coeffs(sec[3:])))


def initial_state(sos: NDArray[np.float64], x0: NDArray[np.float64],
                   initial: str) -> NDArray[np.float64]:
    """``zi`` of shape (n_sections, *x0.shape, 2): at rest, or steady for a constant ``x0``."""
    zi = np.zeros((sos.shape[0], *x0.shape, 2))
    if initial == 'steady':
        zi += iir.steady_state(sos).reshape(sos.shape[0], *([1] * x0.ndim), 2) * x0[..., None]
    return zi


def weight(x: ArrayLike, fs: float, *, axis: int = -1, curve: str = 'Wb',
           initial: str = 'steady') -> NDArray[np.float64]:
    """Frequency-weighted acceleration, filtered in time.

    Parameters
    ----------
    x : array_like
        Uniformly sampled acceleration in m/s^2 (gravity may be present: every weighting has
        zero gain at DC).
    fs : float
        Sample rate in Hz, >= 60.
    axis : int
        The time axis.
    curve : str
        One of :data:`CURVES` (see :func:`weighting_sos`).
    initial : {'steady', 'rest'}
        The filter state before the first sample: ``'steady'`` (default) as if ``x[0]`` had
        been applied for ever, so a gravity offset starts no transient; ``'rest'``: all zero.

    Returns
    -------
    ndarray
        Same shape as ``x``, in m/s^2.
    """
    choice('initial', initial, INITIALS)
    fs = float(at_least('fs', fs, MIN_FS_HZ, ' Hz'))
    a = np.moveaxis(finite_array('x', x), axis, -1)
    if a.shape[-1] == 0:
        raise InputError(f'x has no samples along {axis=}')
    return np.moveaxis(weight_checked(a, fs, curve, initial), -1, axis)


def weight_checked(a: NDArray[np.float64], fs: float, curve: str,
                   initial: str = 'steady') -> NDArray[np.float64]:
    """:func:`weight` along the last axis of an array already validated (finite, non-empty)."""
    sos = weighting_sos(curve, fs)
    zi = initial_state(sos, a[..., 0], initial)
    y, _ = iir.sosfilt(sos, a, zi)
    return y


class WeightingFilter:
    """A weighting filter that keeps its state across pushes (one channel).

    ``push`` of any chunking returns the same samples as :func:`weight` on the whole record
    (to rounding, ~1e-15 relative), because the second-order sections' state ``zi`` carries
    over. No clock is read: the caller owns the time grid.

    Parameters
    ----------
    curve : str
        One of :data:`CURVES`.
    fs : float
        Sample rate in Hz, >= 60.
    initial : {'steady', 'rest'}
        As in :func:`weight`, applied at the first sample pushed (and after :meth:`reset`).
    """

    def __init__(self, curve: str, fs: float, *, initial: str = 'steady') -> None:
        choice('initial', initial, INITIALS)
        self.curve = curve
        self.fs = float(at_least('fs', fs, MIN_FS_HZ, ' Hz'))
        self.initial = initial
        self._sos = weighting_sos(curve, self.fs)
        self._plan = iir.block_plan(self._sos)
        self._zi: NDArray[np.float64] | None = None

    def reset(self) -> None:
        """Forget the state (a restart after a long gap)."""
        self._zi = None

    def push(self, x: ArrayLike) -> NDArray[np.float64]:
        """Filter the next samples (1-D, m/s^2) and return as many weighted samples."""
        a = finite_array('x', x)
        if a.ndim != 1:
            raise InputError(f'x must be 1-D, got shape {a.shape}')
        if a.size == 0:
            return np.zeros(0)
        return self.push_rows(a[None, :])[0]

    def push_rows(self, rows: NDArray[np.float64]) -> NDArray[np.float64]:
        """:meth:`push` of one channel given as a (1, n) array already validated (finite)."""
        return push_shared([self], rows)[0]

    def _start(self, rows: NDArray[np.float64]) -> NDArray[np.float64]:
        if self._zi is None:
            self._zi = (self._plan.steady[None, :] * rows[0, 0] if self.initial == 'steady'
                        else np.zeros((1, self._plan.steady.size)))   # balanced state
        return self._zi


def push_shared(filters: list[WeightingFilter], rows: NDArray[np.float64]
                ) -> list[NDArray[np.float64]]:
    """:meth:`WeightingFilter.push_rows` of several filters fed the same (1, n) samples.

    Returns one (1, n) array per filter.

    Each output is what that filter's ``push_rows(rows)`` gives (and its state moves on the
    same way); the blocks' forward transform is computed once for all of them
    (:func:`~trc_monitor.comfort.iir.filter_rows_shared`).
    """
    states = [f._start(rows) for f in filters]
    res = iir.filter_rows_shared([f._plan for f in filters], rows, states)
    for f, (_, zi) in zip(filters, res):
        f._zi = zi
    return [y for y, _ in res]


def push_jobs(jobs: list[tuple[WeightingFilter, int]], rows: NDArray[np.float64],
              out: list[NDArray[np.float64]] | None = None) -> list[NDArray[np.float64]]:
    """:meth:`WeightingFilter.push_rows` of several filters, each fed one row of ``rows``
    (r, n): ``jobs`` are ``(filter, row)``; one (1, n) array per job (or written into ``out``).

    Each output is what ``filter.push_rows(rows[row:row + 1])`` gives, and each filter's state
    moves on the same way; the transforms of the blocks are batched
    (:func:`~trc_monitor.comfort.iir.filter_jobs`). A filter appears at most once.
    """
    res = iir.filter_jobs(rows, [(f._plan, i, f._start(rows[i:i + 1])) for f, i in jobs], out)
    for (f, _), (_, zi) in zip(jobs, res):
        f._zi = zi
    return [y for y, _ in res]
