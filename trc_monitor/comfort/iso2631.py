"""ISO 2631-1:1997 evaluation of time-filtered acceleration: a_w, running RMS, MTVV, VDV, crest.

* basic method (§6.1, eq. 1): ``a_w = sqrt((1/T) int a_w(t)^2 dt)``;
* running RMS (§6.3.1): linear, eq. 2, ``a_w(t0) = sqrt((1/tau) int_{t0-tau}^{t0} a_w^2 dt)``,
  or exponential, eq. 3, ``sqrt((1/tau) int_{-inf}^{t0} a_w^2 exp((t - t0)/tau) dt)``; tau = 1 s
  recommended; MTVV (eq. 4) = the maximum of the running RMS;
* fourth-power vibration dose value (§6.3.2, eq. 5): ``VDV = (int a_w^4 dt)^(1/4)`` in m/s^1.75;
* crest factor (§6.2): peak |a_w| / a_w;
* the basic method may underestimate (§6.3.3) when the crest factor exceeds 9, or
  MTVV / a_w > 1.5, or VDV / (a_w T^(1/4)) > 1.75: reported as ``basic_method_sufficient``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trc_monitor.base.errors import InputError
from trc_monitor.base.validate import at_least, choice, finite_array, positive
from trc_monitor.comfort.filters import MIN_FS_HZ, WeightingFilter, weight, weight_checked

RUNNING = ('linear', 'exponential')
CREST_LIMIT = 9.0
MTVV_RATIO_LIMIT = 1.5
VDV_RATIO_LIMIT = 1.75


@dataclass(frozen=True, kw_only=True)
class Iso2631Result:
    """The ISO 2631-1 values of one weighted record, and whether the basic method suffices."""

    curve: str
    duration_s: float
    aw_mps2: float
    peak_mps2: float
    crest_factor: float
    mtvv_mps2: float
    vdv_mps175: float
    mtvv_ratio: float
    vdv_ratio: float
    basic_method_sufficient: bool
    reasons: tuple[str, ...]


def _record(name: str, a_w: ArrayLike) -> NDArray[np.float64]:
    a = finite_array(name, a_w)
    if a.ndim != 1 or a.size < 2:
        raise InputError(f'{name} must be a 1-D record of >= 2 samples, got shape {a.shape}')
    return a


def running_rms(a_w: ArrayLike, fs: float, *, tau_s: float = 1.0,
                method: str = 'linear') -> NDArray[np.float64]:
    """ISO 2631-1 §6.3.1 running RMS of a weighted record ``a_w`` (m/s^2).

    Parameters
    ----------
    a_w : array_like
        The *weighted* acceleration, 1-D, uniformly sampled.
    fs : float
        Sample rate in Hz.
    tau_s : float
        The integration time, 1 s recommended.
    method : {'linear', 'exponential'}
        ``'linear'`` (eq. 2): the mean square of the last ``round(tau fs)`` samples, one value
        per complete window (the output starts at sample ``round(tau fs) - 1``);
        ``'exponential'`` (eq. 3): ``y_k = exp(-1/(tau fs)) y_{k-1} + a_k^2 / (tau fs)`` from 0,
        one value per sample (the rectangle rule of eq. 3).
    """
    choice('method', method, RUNNING)
    fs = positive('fs', fs)
    tau_s = positive('tau_s', tau_s)
    a = _record('a_w', a_w)
    sq = a * a
    if method == 'linear':
        n = int(round(tau_s * fs))
        if n < 1 or n > a.size:
            raise InputError(f'{tau_s=:g} s is {n} samples at fs={fs:g} Hz; the record has '
                             f'{a.size}')
        c = np.concatenate([[0.0], np.cumsum(sq)])
        return np.sqrt(np.maximum(c[n:] - c[:-n], 0.0) / n)
    from scipy.signal import lfilter
    alpha = float(np.exp(-1.0 / (tau_s * fs)))
    y = lfilter([1.0 / (tau_s * fs)], [1.0, -alpha], sq)
    return np.sqrt(y)


def fourth_power_sum(sq: NDArray[np.float64]) -> float:
    """``sum(sq ** 2)`` of squares ``sq`` (1-D), numpy's pairwise sum, not BLAS.

    ``np.dot(sq, sq)`` goes to OpenBLAS, which splits a long vector across its threads: on a
    busy machine each call then waits for them (1.5 ms for 10 240 samples against 10 us), and
    the rounding depends on the thread count. The sum here is the same on any setting.
    """
    return float(np.add.reduce(np.multiply(sq, sq)))


def vdv(a_w: ArrayLike, fs: float) -> float:
    """ISO 2631-1 §6.3.2 eq. 5 fourth-power vibration dose value, ``(sum a^4 / fs)^(1/4)``."""
    fs = positive('fs', fs)
    a = _record('a_w', a_w)
    sq = a * a
    return float((fourth_power_sum(sq) / fs) ** 0.25)


def evaluate(x: ArrayLike, fs: float, *, curve: str = 'Wk', tau_s: float = 1.0,
             running: str = 'linear', weighted: bool = False) -> Iso2631Result:
    """ISO 2631-1 evaluation of one record: a_w, peak, crest factor, MTVV, VDV and the §6.3.3 rule.

    Parameters
    ----------
    x : array_like
        Acceleration in m/s^2 (1-D): raw (then weighted here with ``curve``) or already
        weighted (``weighted=True``).
    fs : float
        Sample rate in Hz (>= 60 when weighting here).
    curve : {'Wk', 'Wd', 'Wb', 'Wc'}
        Wk vertical and Wd horizontal for ISO 2631-1 comfort and health; Wb per ISO 2631-4.
    tau_s, running
        The running RMS of MTVV (:func:`running_rms`).
    weighted : bool
        ``x`` is already frequency weighted.

    Returns
    -------
    Iso2631Result
        ``basic_method_sufficient`` is False when crest factor > 9, MTVV/a_w > 1.5 or
        VDV/(a_w T^(1/4)) > 1.75; ``reasons`` names which. A record with ``a_w = 0`` gives
        ratios of 0 (nothing to underestimate).
    """
    choice('curve', curve, ('Wk', 'Wd', 'Wb', 'Wc'))
    choice('running', running, RUNNING)
    fs = positive('fs', fs)
    tau_s = positive('tau_s', tau_s)
    a = _record('x', x)
    if weighted:
        return evaluate_weighted(a, fs, curve=curve, tau_s=tau_s, running=running)
    fs = at_least('fs', fs, MIN_FS_HZ, ' Hz')
    return evaluate_weighted(weight_checked(a, fs, curve), fs, curve=curve, tau_s=tau_s,
                             running=running)


def evaluate_weighted(aw_t: NDArray[np.float64], fs: float, *, curve: str, tau_s: float,
                      running: str) -> Iso2631Result:
    """:func:`evaluate` of a validated, weighted 1-D record (arguments checked by the caller)."""
    sq = aw_t * aw_t
    duration = aw_t.size / fs
    aw = float(np.sqrt(np.mean(sq)))
    peak = float(np.sqrt(np.max(sq)))
    if running == 'linear':
        n = int(round(tau_s * fs))
        if n < 1 or n > sq.size:
            raise InputError(f'{tau_s=:g} s is {n} samples at fs={fs:g} Hz; the record has '
                             f'{sq.size}')
        c = np.cumsum(sq)
        best = max(float(c[n - 1]), float(np.max(c[n:] - c[:-n])) if sq.size > n else 0.0)
        mtvv = float(np.sqrt(max(best, 0.0) / n))
    else:
        mtvv = float(np.max(running_rms(aw_t, fs, tau_s=tau_s, method=running)))
    dose = float((fourth_power_sum(sq) / fs) ** 0.25)
    return result_from(curve=curve, duration_s=duration, aw_mps2=aw, peak_mps2=peak,
                       mtvv_mps2=mtvv, vdv_mps175=dose)


def result_from(*, curve: str, duration_s: float, aw_mps2: float, peak_mps2: float,
                mtvv_mps2: float, vdv_mps175: float) -> Iso2631Result:
    """The ratios and the §6.3.3 rule from a_w, peak, MTVV and VDV."""
    aw = aw_mps2
    if aw > 0.0:
        crest = peak_mps2 / aw
        r_mtvv = mtvv_mps2 / aw
        r_vdv = vdv_mps175 / (aw * duration_s ** 0.25)
    else:
        crest = r_mtvv = r_vdv = 0.0
    reasons = tuple(name for name, bad in (('crest_factor', crest > CREST_LIMIT),
                                           ('mtvv_ratio', r_mtvv > MTVV_RATIO_LIMIT),
                                           ('vdv_ratio', r_vdv > VDV_RATIO_LIMIT)) if bad)
    return Iso2631Result(curve=curve, duration_s=duration_s, aw_mps2=aw, peak_mps2=peak_mps2,
                         crest_factor=crest, mtvv_mps2=mtvv_mps2, vdv_mps175=vdv_mps175,
                         mtvv_ratio=r_mtvv, vdv_ratio=r_vdv,
                         basic_method_sufficient=not reasons, reasons=reasons)


def aw_windows(x: ArrayLike, fs: float, *, axis: int = -1, curve: str = 'Wk',
               window_s: float | None = None) -> NDArray[np.float64] | float:
    """ISO 2631-1 basic a_w (eq. 1) of the time-weighted record, whole or per window.

    ``window_s=None`` gives one value per record; otherwise one per complete, non-overlapping
    window of ``round(window_s fs)`` samples along the last axis (the rest forms none).
    """
    choice('curve', curve, ('Wk', 'Wd', 'Wb', 'Wc'))
    y = np.moveaxis(weight(x, fs, axis=axis, curve=curve), axis, -1)
    if window_s is None:
        out = np.sqrt(np.mean(y * y, axis=-1))
        return float(out) if out.ndim == 0 else out
    n = int(round(positive('window_s', window_s) * fs))
    if n < 2:
        raise InputError(f'{window_s=:g} s is {n} samples at fs={fs:g} Hz; need >= 2')
    nb = y.shape[-1] // n
    b = y[..., :nb * n].reshape(*y.shape[:-1], nb, n)
    return np.sqrt(np.mean(b * b, axis=-1))


class Iso2631Stream:
    """The ISO 2631-1 evaluation of a run, pushed in chunks of a uniform grid (one channel).

    ``push(x)`` filters the next samples (m/s^2, gravity may be present; the filter of
    :class:`~trc_monitor.comfort.filters.WeightingFilter`) and adds them to the sums of a_w,
    peak, VDV and the linear 1 s running RMS; only the last ``tau_s`` of squares is kept.
    ``restart()`` after a grid restart (a silence) starts the filter and the running RMS afresh
    but keeps the sums, so the run's a_w and VDV cover the measured time and its MTVV the
    largest 1 s anywhere. Any chunking gives :func:`evaluate` of the whole record (one piece)
    to rounding.
    """

    #: Squares summed per cumulative sum (bounds its rounding; see :meth:`push`).
    PIECE = 65536

    def __init__(self, fs: float, *, curve: str = 'Wk', tau_s: float = 1.0) -> None:
        choice('curve', curve, ('Wk', 'Wd', 'Wb', 'Wc'))
        self.fs = float(at_least('fs', fs, MIN_FS_HZ, ' Hz'))
        self.curve = curve
        self.tau_s = positive('tau_s', tau_s)
        self._n_tau = max(1, int(round(self.tau_s * self.fs)))
        self._sum_sq = self._sum_q = self._peak_sq = 0.0
        self._best = -1.0            # the largest sum of n_tau squares so far (none yet)
        self._samples = 0
        self.restart()

    def restart(self) -> None:
        """A new grid piece: filter state and running window afresh; totals kept."""
        self._filter = WeightingFilter(self.curve, self.fs)
        self._tail = np.zeros(0)     # the last (< n_tau) squares of this piece

    def push(self, x: ArrayLike) -> None:
        """Add the next samples (1-D, m/s^2, finite)."""
        a = finite_array('x', x)
        if a.ndim != 1:
            raise InputError(f'x must be 1-D, got shape {a.shape}')
        if a.size == 0:
            return
        self.push_weighted(self._filter.push_rows(a[None, :])[0])

    @property
    def filter(self) -> WeightingFilter:
        """The stream's weighting filter (of the current piece)."""
        return self._filter

    def push_weighted(self, y: NDArray[np.float64]) -> None:
        """Add the next samples already weighted by :attr:`curve` (1-D, finite, validated).

        For a caller that runs the same filter anyway (the monitor core takes the Wd lateral
        of its EN 12299 stream): ``push_weighted(WeightingFilter(curve, fs).push(x))`` adds
        what ``push(x)`` adds. Within one piece use one or the other: this does not move the
        stream's own filter.
        """
        if y.size == 0:
            return
        n = self._n_tau
        for i in range(0, y.size, self.PIECE):
            part = y[i:i + self.PIECE]
            # the tail and the new squares in one array, the squares written in place
            lt = self._tail.size
            ext = np.empty(lt + part.size)
            ext[:lt] = self._tail
            sq = np.multiply(part, part, out=ext[lt:])    # y ** 2 is y * y
            self._sum_sq += float(np.add.reduce(sq))       # ndarray.sum without its wrapper
            self._sum_q += fourth_power_sum(sq)
            self._peak_sq = max(self._peak_sq, float(np.maximum.reduce(sq)))
            if ext.size >= n:         # sums of every n consecutive squares of this piece
                cs = np.empty(ext.size + 1)
                cs[0] = 0.0
                np.cumsum(ext, out=cs[1:])
                self._best = max(self._best, float(np.maximum.reduce(cs[n:] - cs[:-n])))
            self._tail = ext[ext.size - min(ext.size, n - 1):]
        self._samples += y.size

    def result(self) -> Iso2631Result | None:
        """The run so far; None before one running-RMS interval (``tau_s``) of samples."""
        if self._samples < self._n_tau:
            return None
        return result_from(curve=self.curve, duration_s=self._samples / self.fs,
                           aw_mps2=float(np.sqrt(self._sum_sq / self._samples)),
                           peak_mps2=float(np.sqrt(self._peak_sq)),
                           mtvv_mps2=float(np.sqrt(max(self._best, 0.0) / self._n_tau)),
                           vdv_mps175=float((self._sum_q / self.fs) ** 0.25))
