"""The frequency-domain engine: weighted mean squares of windows, by rFFT and Parseval.

For a real window ``x`` of ``n`` samples with DFT ``X``, Parseval's theorem gives
``mean(x^2) = (1/n^2) sum_k c_k |X_k|^2`` over the rFFT bins, with ``c_k = 1`` for the DC bin (and
the Nyquist bin when ``n`` is even) and ``c_k = 2`` otherwise. Weighting the spectrum by ``W(f_k)``
and keeping only the band gives the mean square of the weighted signal,
``a_w,rms^2 = (1/n^2) sum_k c_k W(f_k)^2 |X_k|^2``, with no inverse FFT. No taper is applied: a
taper would scale the mean square by its own mean square and needs a correction, while the
rectangular window is exact for whole periods and unbiased on average otherwise (see
``docs/comfort-core.md``).
"""
from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import Any, TypeVar, cast, get_args

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trc_monitor.base.enums import Detrend, Direction
from trc_monitor.base.errors import InputError
from trc_monitor.base.validate import band as check_band
from trc_monitor.base.validate import choice, finite_array, positive
from trc_monitor.comfort.weighting import iso_weighting, sperling_b

DETRENDS: tuple[Detrend, ...] = get_args(Detrend)
SPERLING_BAND_HZ = (0.5, 30.0)
#: bytes of weight matrices and ramps kept per cached function: the rolling windows (one n,
#: 25-51 kB at 5 s and 640 Hz) hit it every hop; traverses have a new n nearly every time and
#: must not fill memory (issue 14, class 9)
CACHE_BYTES = 1024 * 1024

F = TypeVar('F', bound=Callable[..., Any])


def _nbytes(v: Any) -> int:
    if isinstance(v, tuple):
        return sum(_nbytes(x) for x in v)
    return int(getattr(v, 'nbytes', 64))


def byte_bounded_cache(max_bytes: int = CACHE_BYTES) -> Callable[[F], F]:
    """An LRU cache bounded by the bytes of the arrays it holds, not by its entry count.

    ``functools.lru_cache(maxsize=128)`` of arrays of n samples holds up to 128 * n * 8 bytes
    per function: traverse lengths differ nearly every time (odometry noise, changing speed),
    so it kept growing with the largest traverses (a 600 s traverse at 640 Hz is 3 MB an
    entry). Here the least recently used entries go once the total exceeds ``max_bytes``; an
    entry larger than that is computed and not kept.
    """
    def wrap(fn: F) -> F:
        store: OrderedDict[Hashable, Any] = OrderedDict()
        size = [0]

        def cached(*args: Hashable) -> Any:
            hit = store.get(args)
            if hit is not None:
                store.move_to_end(args)
                return hit
            value = fn(*args)
            b = _nbytes(value)
            if b <= max_bytes:
                store[args] = value
                size[0] += b
                while size[0] > max_bytes:
                    _, old = store.popitem(last=False)
                    size[0] -= _nbytes(old)
            return value

        def cache_bytes() -> int:
            return size[0]

        cached.cache_bytes = cache_bytes        # type: ignore[attr-defined]
        cached.__wrapped__ = fn                 # type: ignore[attr-defined]
        cached.__doc__, cached.__name__ = fn.__doc__, fn.__name__
        return cached  # type: ignore[return-value]
    return wrap


@dataclass(frozen=True, kw_only=True)
class Weighting:
    """One frequency weighting and the band it is applied in.

    ``kind`` is ``'sperling'`` (``curve`` = 'vertical' | 'lateral'), ``'iso'`` (``curve`` = 'Wb' |
    'Wd' | 'Wk') or ``'flat'`` (unweighted, for checks). Bins outside ``band_hz`` get weight 0;
    ``band_hz=None`` keeps every bin. The DC bin always gets weight 0.
    """

    kind: str
    curve: str = ''
    band_hz: tuple[float, float] | None = None

    def magnitude(self, f_hz: NDArray[np.float64]) -> NDArray[np.float64]:
        """The weighting magnitude at ``f_hz``, zero outside the band."""
        choice('kind', self.kind, ('sperling', 'iso', 'flat'))
        if self.kind == 'sperling':
            w = sperling_b(f_hz, direction=cast(Direction, self.curve))  # checked there
        elif self.kind == 'iso':
            w = iso_weighting(f_hz, curve=self.curve)
        else:
            w = np.ones_like(f_hz)
        if self.band_hz is not None:
            lo, hi = self.band_hz
            w = np.where((f_hz >= lo - 1e-12) & (f_hz <= hi + 1e-12), w, 0.0)
        return w


def sperling_weighting(direction: Direction = 'vertical') -> Weighting:
    """The paper's weighting: Sperling's B(f) in 0.5-30 Hz."""
    return Weighting(kind='sperling', curve=direction, band_hz=SPERLING_BAND_HZ)


@byte_bounded_cache()
def power_weights(n: int, fs: float, weightings: tuple[Weighting, ...]) -> NDArray[np.float64]:
    """Matrix ``(n//2 + 1, len(weightings))`` mapping ``|X_k|^2`` to weighted mean squares."""
    f = np.asarray(np.fft.rfftfreq(n, d=1.0 / fs), dtype=np.float64)
    c = np.full(f.size, 2.0)
    c[0] = 1.0
    if n % 2 == 0:
        c[-1] = 1.0
    cols = []
    for w in weightings:
        if w.band_hz is not None:
            check_band('band_hz', w.band_hz, fs)
        mag = w.magnitude(f)
        mag[0] = 0.0  # the mean is never part of a comfort index
        cols.append(c * mag * mag / (float(n) * float(n)))
    m = np.ascontiguousarray(np.stack(cols, axis=1))
    m.setflags(write=False)
    return m


@byte_bounded_cache()
def _interleaved_weights(n: int, fs: float, weightings: tuple[Weighting, ...]
                         ) -> NDArray[np.float64]:
    m = np.repeat(power_weights(n, fs, weightings), 2, axis=0)
    m.setflags(write=False)
    return m


@byte_bounded_cache()
def _ramp(n: int) -> tuple[NDArray[np.float64], float, NDArray[np.float64]]:
    """Zero-mean ramp, its squared norm, and its rFFT as interleaved (re, im) floats."""
    r = np.arange(n, dtype=np.float64) - (n - 1) / 2.0
    spec = np.fft.rfft(r).view(np.float64)
    for a in (r, spec):
        a.setflags(write=False)
    return r, float(r @ r), spec


def weighted_mean_squares(
    x: NDArray[np.float64], fs: float, weightings: tuple[Weighting, ...], *, detrend_kind: str
) -> NDArray[np.float64]:
    """Weighted mean squares of the rows of ``x`` (last axis = time), one column per weighting.

    The mean needs no removal here: every weighting is zero at DC, so a constant (gravity, a
    bias) changes only the DC bin, which is dropped. The linear trend (a slow bias drift) is
    removed in the frequency domain, ``X_k - slope * R_k`` with ``R`` the DFT of the zero-mean
    ramp: by linearity that is the DFT of the detrended window. ``x`` must be finite; this inner
    routine, shared by batch and stream, does not validate.
    """
    return spectral_plan(x.shape[-1], fs, weightings, detrend_kind).mean_squares(x)


@dataclass(frozen=True, eq=False)
class SpectralPlan:
    """What :func:`weighted_mean_squares` needs for windows of one length: the ramp of the
    linear detrend (None for 'constant'), its squared norm and rFFT, and the weight matrix.

    A stream of windows of one length (the rolling windows) makes it once and calls
    :meth:`mean_squares`, the same operations as :func:`weighted_mean_squares`.
    """

    ramp: NDArray[np.float64] | None
    ramp_norm: float
    ramp_spec: NDArray[np.float64] | None
    weights: NDArray[np.float64]

    def mean_squares(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """:func:`weighted_mean_squares` of the rows of ``x`` (finite, not validated)."""
        # numpy's pocketfft: the same numbers as scipy.fft's here, without its 0.3 s import
        return self.mean_squares_of(x, np.fft.rfft(x, axis=-1))

    def mean_squares_of(self, x: NDArray[np.float64], spectrum: NDArray[np.complex128]
                        ) -> NDArray[np.float64]:
        """:meth:`mean_squares` of ``x`` given its rFFT ``spectrum`` (rows of one C-contiguous
        array, overwritten): the steps after the transform, the same operations."""
        spec = spectrum.view(np.float64)
        if self.ramp is not None and self.ramp_spec is not None:
            slope = (x @ self.ramp) / self.ramp_norm
            spec -= slope[..., None] * self.ramp_spec
        np.multiply(spec, spec, out=spec)
        return np.asarray(spec @ self.weights)


def spectral_plan(n: int, fs: float, weightings: tuple[Weighting, ...],
                  detrend_kind: str) -> SpectralPlan:
    """The :class:`SpectralPlan` of windows of ``n`` samples (its arrays from the caches)."""
    choice('detrend', detrend_kind, DETRENDS)
    weights = _interleaved_weights(n, float(fs), weightings)
    if detrend_kind == 'linear' and n > 1:
        r, rr, rspec = _ramp(n)
        return SpectralPlan(ramp=r, ramp_norm=rr, ramp_spec=rspec, weights=weights)
    return SpectralPlan(ramp=None, ramp_norm=0.0, ramp_spec=None, weights=weights)


def weighted_rms(
    x: ArrayLike,
    fs: float,
    *,
    axis: int = -1,
    weighting: Weighting | None = None,
    detrend_kind: str = 'linear',
) -> NDArray[np.float64] | float:
    """RMS of the frequency-weighted signal, in the unit of ``x``.

    Parameters
    ----------
    x : array_like
        Uniformly sampled acceleration (m/s^2), one window along ``axis``.
    fs : float
        Sample rate in Hz.
    axis : int
        The time axis.
    weighting : Weighting, optional
        Default: Sperling vertical in 0.5-30 Hz.
    detrend_kind : {'linear', 'constant'}
        Remove the least-squares line, or only the mean (which the weighting drops anyway).
    """
    fs = positive('fs', fs)
    a = np.moveaxis(finite_array('x', x), axis, -1)
    if a.shape[-1] < 2:
        raise InputError(f'x has {a.shape[-1]} samples along {axis=}; need >= 2')
    w = weighting if weighting is not None else sperling_weighting()
    ms = weighted_mean_squares(np.ascontiguousarray(a), fs, (w,), detrend_kind=detrend_kind)
    out = np.sqrt(ms[..., 0])
    return float(out) if out.ndim == 0 else out
