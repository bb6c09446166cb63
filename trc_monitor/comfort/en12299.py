"""EN 12299 ride comfort from time-filtered accelerations: C_c per 5 s block, N_MV, N_VD, N_VA.

* Continuous comfort ``C_c`` (EN 12299 §6, the "continuous comfort" evaluation): the RMS over
  each 5 s block of the Wb-weighted vertical (``C_cz``) or Wd-weighted lateral (``C_cy``)
  acceleration, the filters running continuously across blocks
  (:mod:`trc_monitor.comfort.filters`).
* Mean comfort, simplified method (floor only): ``N_MV = 6 sqrt((a_XP95^Wd)^2 + (a_YP95^Wd)^2
  + (a_ZP95^Wb)^2)``, each term the 95th percentile of the sixty 5 s values of one 5 min period
  (:func:`trc_monitor.comfort.standards.mean_comfort_nmv`).
* Complete methods: standing ``N_VD = 3 sqrt(16 (a_XP50^Wd)^2 + 4 (a_YP50^Wd)^2 +
  (a_ZP50^Wb)^2) + 5 a_YP95^Wd`` uses floor values only (50th and 95th percentiles), so one
  carbody floor IMU with three axes gives it; seated ``N_VA = 4 a_ZP95^Wb + 2 sqrt((a_YA95^Wd)^2
  + (a_ZA95^Wb)^2) + 4 a_XD95^Wc`` needs the seat pan (A) and backrest (D) too, which a carbody
  IMU cannot give. The letters say where each value is measured: P floor (plancher), A seat
  pan (assise), D backrest (dossier); N_VD has P terms only. These two formulas and their
  constants are from UIC 513 / EN 12299 as transcribed in secondary sources; they are not
  checked against the standard's own text (``docs/standards-sources.md``).
* A 5 min period is evaluated only from sixty *measured* 5 s values: a block that holds grid
  samples filled across a gap is not a measurement, so a period containing one has no N_MV and
  no N_VD, and says why (``reason='gap'``). The same rule runs in the batch path
  (:func:`mean_comfort_periods`, with ``block_valid``) and the stream (:class:`En12299Stream`,
  with ``filled``), so live and replay agree (``docs/standards-sources.md``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trc_monitor.base.enums import Direction
from trc_monitor.base.errors import InputError
from trc_monitor.base.validate import choice, finite_array, positive
from trc_monitor.comfort.filters import WeightingFilter, weight
from trc_monitor.comfort.standards import mean_comfort_nmv, nmv_class, rms_percentile

BLOCK_S = 5.0
"""The EN 12299 averaging block for C_c and for the 5 s values of N_MV."""
BLOCKS_PER_PERIOD = 60
"""N_MV is evaluated over 5 min = 60 blocks of 5 s."""
PERIOD_GAP = 'gap'
"""Why a period has no N_MV: one of its blocks holds samples filled across a gap."""
CC_CURVES = {'vertical': 'Wb', 'lateral': 'Wd', 'longitudinal': 'Wd'}


def block_samples(fs: float, block_s: float = BLOCK_S) -> int:
    """The number of samples of one block; ``block_s * fs`` must be a whole number."""
    fs = positive('fs', fs)
    block_s = positive('block_s', block_s)
    n = int(round(block_s * fs))
    if n < 2 or abs(n - block_s * fs) > 1e-6 * max(1.0, n):
        raise InputError(f'{block_s=:g} s at fs={fs:g} Hz is {block_s * fs:g} samples; '
                         'it must be a whole number >= 2')
    return n


def comfort_cc(x: ArrayLike, fs: float, *, axis: int = -1, direction: Direction = 'vertical',
               block_s: float = BLOCK_S, initial: str = 'steady') -> NDArray[np.float64]:
    """EN 12299 continuous comfort C_c: RMS of the weighted acceleration per 5 s block.

    Parameters
    ----------
    x : array_like
        Carbody floor acceleration in m/s^2, uniformly sampled along ``axis`` from the start of
        the first block (gravity may be present).
    fs : float
        Sample rate in Hz, >= 60; ``block_s * fs`` must be a whole number.
    direction : {'vertical', 'lateral', 'longitudinal'}
        Wb for vertical (C_cz), Wd for lateral (C_cy) and longitudinal (C_cx).
    block_s : float
        The block, 5 s in the standard.
    initial : {'steady', 'rest'}
        The filters' state before the first sample (:func:`~trc_monitor.comfort.filters.weight`).

    Returns
    -------
    ndarray
        C_c in m/s^2, one value per *complete* block along the last axis; the samples after the
        last complete block (fewer than ``block_s * fs``) form no C_c value.
    """
    choice('direction', direction, CC_CURVES)
    n = block_samples(fs, block_s)
    y = np.moveaxis(weight(x, fs, axis=axis, curve=CC_CURVES[direction], initial=initial),
                    axis, -1)
    nb = y.shape[-1] // n
    blocks = y[..., :nb * n].reshape(*y.shape[:-1], nb, n)
    return np.sqrt(np.mean(blocks * blocks, axis=-1))


def _three_series(cc_x_mps2: ArrayLike, cc_y_mps2: ArrayLike,
                  cc_z_mps2: ArrayLike) -> list[NDArray[np.float64]]:
    """The three 5 s C_c series, validated: finite, 1-D and of one length."""
    series = [finite_array(n, v) for n, v in (('cc_x_mps2', cc_x_mps2),
                                              ('cc_y_mps2', cc_y_mps2),
                                              ('cc_z_mps2', cc_z_mps2))]
    if len({s.shape for s in series}) != 1 or series[0].ndim != 1:
        raise InputError('cc_x_mps2, cc_y_mps2 and cc_z_mps2 must be 1-D and of one length, got '
                         f'shapes {[s.shape for s in series]}')
    return series


def nmv_series(cc_x_mps2: ArrayLike, cc_y_mps2: ArrayLike, cc_z_mps2: ArrayLike, *,
               blocks_per_period: int = BLOCKS_PER_PERIOD) -> NDArray[np.float64]:
    """N_MV of each complete 5 min period of three 5 s C_c series (simplified method).

    Returns one value per ``blocks_per_period`` consecutive blocks; a last incomplete period
    gives none.
    """
    series = _three_series(cc_x_mps2, cc_y_mps2, cc_z_mps2)
    k = int(blocks_per_period)
    if k < 1:
        raise InputError(f'{blocks_per_period=} must be >= 1')
    periods = series[0].size // k
    return np.array([mean_comfort_nmv(*(s[p * k:(p + 1) * k] for s in series))
                     for p in range(periods)])


@dataclass(frozen=True, kw_only=True)
class MeanComfortPeriod:
    """The EN 12299 mean comfort of one 5 min period, or why it has none."""

    blocks: int
    """5 s blocks in the period (60 in the standard)."""
    invalid_blocks: int
    """Blocks of the period that hold samples filled across a gap (not measured)."""
    nmv: float | None
    nmv_class: str | None
    nvd: float | None
    """Standing comfort N_VD of the same period (floor values only, as N_MV)."""
    reason: str | None
    """None when the values are set; :data:`PERIOD_GAP` when a block of the period is invalid."""

    @property
    def valid(self) -> bool:
        """Whether every block of the period was measured, so N_MV and N_VD are set."""
        return self.reason is None


def mean_comfort_period(cc_x_mps2: ArrayLike, cc_y_mps2: ArrayLike, cc_z_mps2: ArrayLike, *,
                        invalid_blocks: int = 0) -> MeanComfortPeriod:
    """N_MV, its class and N_VD of one period's 5 s values, or none when a block is invalid.

    The percentiles of EN 12299 are taken over the period's measured 5 s values; a value over
    samples filled across a gap is not one, so ``invalid_blocks > 0`` gives no N_MV and no
    N_VD (``reason='gap'``) rather than a number from a shortened or interpolated sample.
    """
    cols = [finite_array(n, v) for n, v in (('cc_x_mps2', cc_x_mps2),
                                            ('cc_y_mps2', cc_y_mps2),
                                            ('cc_z_mps2', cc_z_mps2))]
    bad = int(invalid_blocks)
    if bad < 0 or bad > cols[0].size:
        raise InputError(f'{invalid_blocks=} must be between 0 and the {cols[0].size} blocks')
    if bad:
        return MeanComfortPeriod(blocks=cols[0].size, invalid_blocks=bad, nmv=None,
                                 nmv_class=None, nvd=None, reason=PERIOD_GAP)
    nmv = mean_comfort_nmv(*cols)
    return MeanComfortPeriod(blocks=cols[0].size, invalid_blocks=0, nmv=nmv,
                             nmv_class=nmv_class(nmv), nvd=standing_comfort_nvd(*cols),
                             reason=None)


def mean_comfort_periods(cc_x_mps2: ArrayLike, cc_y_mps2: ArrayLike, cc_z_mps2: ArrayLike, *,
                         block_valid: ArrayLike | None = None,
                         blocks_per_period: int = BLOCKS_PER_PERIOD) -> list[MeanComfortPeriod]:
    """The mean comfort of each complete 5 min period of three 5 s C_c series (batch path).

    Parameters
    ----------
    cc_x_mps2, cc_y_mps2, cc_z_mps2 : array_like
        1-D series of 5 s values (Wd longitudinal, Wd lateral, Wb vertical), one length.
    block_valid : array_like of bool, optional
        Per block, whether it was measured whole (no sample filled across a gap); all True by
        default. A period with a False block has no N_MV (``reason='gap'``).
    blocks_per_period : int
        60 in the standard (5 min of 5 s blocks).

    Returns
    -------
    list of MeanComfortPeriod
        One per complete period; a last incomplete period gives none.
    """
    series = _three_series(cc_x_mps2, cc_y_mps2, cc_z_mps2)
    ok = (np.ones(series[0].size, bool) if block_valid is None
          else np.asarray(block_valid, dtype=bool))
    if ok.shape != series[0].shape:
        raise InputError(f'block_valid has shape {ok.shape}; the series have {series[0].shape}')
    k = int(blocks_per_period)
    if k < 1:
        raise InputError(f'{blocks_per_period=} must be >= 1')
    return [mean_comfort_period(*(s[p * k:(p + 1) * k] for s in series),
                                invalid_blocks=int(np.count_nonzero(~ok[p * k:(p + 1) * k])))
            for p in range(series[0].size // k)]


_pct = rms_percentile


def standing_comfort_nvd(cc_x_mps2: ArrayLike, cc_y_mps2: ArrayLike,
                         cc_z_mps2: ArrayLike) -> float:
    """EN 12299 standing comfort N_VD (complete method), from floor values only.

    ``N_VD = 3 sqrt(16 P50(x)^2 + 4 P50(y)^2 + P50(z)^2) + 5 P95(y)``, with x and y the Wd- and
    z the Wb-weighted 5 s RMS values of the floor over 5 min.
    """
    px = _pct('cc_x_mps2', cc_x_mps2, 50.0)
    py = _pct('cc_y_mps2', cc_y_mps2, 50.0)
    pz = _pct('cc_z_mps2', cc_z_mps2, 50.0)
    py95 = _pct('cc_y_mps2', cc_y_mps2, 95.0)
    return float(3.0 * np.sqrt(16 * px * px + 4 * py * py + pz * pz) + 5.0 * py95)


def seated_comfort_nva(cc_z_floor_mps2: ArrayLike, cc_y_seat_mps2: ArrayLike,
                       cc_z_seat_mps2: ArrayLike, cc_x_backrest_mps2: ArrayLike) -> float:
    """EN 12299 seated comfort N_VA (complete method): floor, seat pan and backrest.

    ``N_VA = 4 P95(z floor, Wb) + 2 sqrt(P95(y seat, Wd)^2 + P95(z seat, Wb)^2)
    + 4 P95(x backrest, Wc)``. One carbody IMU gives only the first term: the seat pan and
    backrest need their own sensors.
    """
    zp = _pct('cc_z_floor_mps2', cc_z_floor_mps2, 95.0)
    ya = _pct('cc_y_seat_mps2', cc_y_seat_mps2, 95.0)
    za = _pct('cc_z_seat_mps2', cc_z_seat_mps2, 95.0)
    xd = _pct('cc_x_backrest_mps2', cc_x_backrest_mps2, 95.0)
    return float(4.0 * zp + 2.0 * np.sqrt(ya * ya + za * za) + 4.0 * xd)


@dataclass(frozen=True, kw_only=True)
class ComfortBlock:
    """One finished 5 s block: C_c per axis; N_MV and N_VD when it closes a 5 min period."""

    t_start_ns: int
    t_end_ns: int
    cc_x_mps2: float
    cc_y_mps2: float
    cc_z_mps2: float
    filled_samples: int = 0
    """Samples of the block marked ``filled`` in :meth:`En12299Stream.push` (across a gap)."""
    period_end: bool = False
    """The block closes a 5 min period (N_MV and N_VD are set, or ``period_reason`` says why
    not)."""
    nmv: float | None = None
    nmv_class: str | None = None
    nvd: float | None = None
    """Standing comfort N_VD of the same 5 min period (floor values only, as N_MV)."""
    period_reason: str | None = None
    """On a closing block without N_MV: why (``'gap'``: a block of the period holds filled
    samples)."""


class En12299Stream:
    """EN 12299 C_c blocks and N_MV from chunks of a uniform 3-axis floor acceleration.

    Feed ``push(t_ns, x, y, z, filled=...)`` with the stamp (integer ns) of the chunk's first
    sample, the longitudinal, lateral and vertical samples (m/s^2) and, optionally, which of
    them were filled across a gap; it returns the blocks finished by the chunk. A block with a
    filled sample counts it (``filled_samples``), and the period holding it has no N_MV
    (:func:`mean_comfort_period`). Grid stamps are ``t0 + round(k 1e9 / fs)``; a chunk that
    does not start on the next stamp (half a sample tolerance) raises :class:`InputError`: call
    :meth:`reset` after a gap.
    The filters and the block sums carry over, so any chunking gives the blocks of
    :func:`comfort_cc` on the whole record (to rounding).
    """

    def __init__(self, fs: float, *, block_s: float = BLOCK_S,
                 blocks_per_period: int = BLOCKS_PER_PERIOD, initial: str = 'steady') -> None:
        self.fs = positive('fs', fs)
        self._n = block_samples(self.fs, block_s)
        if int(blocks_per_period) < 1:
            raise InputError(f'{blocks_per_period=} must be >= 1')
        self._per = int(blocks_per_period)
        self._initial = initial
        self.reset()

    def reset(self) -> None:
        """Start afresh (filters, the open block and the 5 min period)."""
        self._filters = [WeightingFilter(CC_CURVES[d], self.fs, initial=self._initial)
                         for d in ('longitudinal', 'lateral', 'vertical')]
        self._t0: int | None = None
        self._seen = 0
        self._sq = np.zeros(3)
        self._fill = 0
        self._filled = 0
        self._period: list[tuple[float, float, float]] = []
        self._period_bad = 0
        self.weighted = np.zeros((3, 0))

    def _stamp(self, k: int) -> int:
        assert self._t0 is not None
        return self._t0 + int(round(k * 1e9 / self.fs))

    def push(self, t_ns: int, x: ArrayLike, y: ArrayLike, z: ArrayLike, *,
             filled: ArrayLike | None = None) -> list[ComfortBlock]:
        """Add one chunk; return the blocks it finishes (possibly none).

        ``filled`` (bool per sample, default none) marks grid samples interpolated across a
        gap: they still run through the filters (the grid is continuous) but make their block
        invalid for the 5 min period.
        """
        chans = [finite_array(n, v) for n, v in (('x', x), ('y', y), ('z', z))]
        if len({c.shape for c in chans}) != 1 or chans[0].ndim != 1:
            shapes = [c.shape for c in chans]
            raise InputError(f'x, y and z must be 1-D of one length, got {shapes}')
        gap = (np.zeros(chans[0].size, bool) if filled is None
               else np.asarray(filled, dtype=bool))
        if gap.shape != chans[0].shape:
            raise InputError(f'filled has shape {gap.shape}; the chunk has {chans[0].shape}')
        return self.push_grid(t_ns, chans[0], chans[1], chans[2], gap)

    def push_grid(self, t_ns: int, x: NDArray[np.float64], y: NDArray[np.float64],
                  z: NDArray[np.float64], filled: NDArray[np.bool_]) -> list[ComfortBlock]:
        """:meth:`push` of a chunk the caller has validated: x, y, z finite float64, 1-D, of
        one length, and ``filled`` a bool array of that length.

        The weighted chunk (rows x, y, z, as the filters gave them) is left in
        :attr:`weighted` until the next push, for a caller that needs the same weighting
        (the ISO 2631-1 Wd lateral of the monitor core).
        """
        gap = filled
        self._follow(t_ns)
        if x.size == 0:
            self.weighted = np.zeros((3, 0))
            return []
        w = np.stack([f.push_rows(c[None, :])[0] for f, c in zip(self._filters, (x, y, z))])
        return self._sums(w, gap)

    @property
    def filters(self) -> list[WeightingFilter]:
        """The x (Wd), y (Wd) and z (Wb) filters, for :meth:`push_weighted`."""
        return self._filters

    def push_weighted(self, t_ns: int, w: NDArray[np.float64],
                      filled: NDArray[np.bool_]) -> list[ComfortBlock]:
        """:meth:`push_grid` of a chunk the caller has put through :attr:`filters` itself:
        ``w`` (3, m) their outputs for x, y, z (as :meth:`push_grid` would compute them)."""
        self._follow(t_ns)
        return self._sums(w, filled)

    def _follow(self, t_ns: int) -> None:
        """Take ``t_ns`` as the first stamp, or check that it is the next grid stamp."""
        t_ns = int(t_ns)
        if self._t0 is None:
            self._t0 = t_ns
        elif abs(t_ns - self._stamp(self._seen)) > 0.5e9 / self.fs:
            raise InputError(f'{t_ns=} is not the next grid stamp {self._stamp(self._seen)}; '
                             'reset() after a gap')

    def _sums(self, w: NDArray[np.float64], gap: NDArray[np.bool_]) -> list[ComfortBlock]:
        self.weighted = w
        out: list[ComfortBlock] = []
        i = 0
        m = w.shape[1]
        while i < m:
            take = min(self._n - self._fill, m - i)
            seg = w[:, i:i + take]
            self._sq += np.einsum('ij,ij->i', seg, seg)
            self._filled += int(np.count_nonzero(gap[i:i + take]))
            self._fill += take
            i += take
            if self._fill == self._n:
                out.append(self._close(self._seen + i))
        self._seen += m
        return out

    def _close(self, end_k: int) -> ComfortBlock:
        cc = np.sqrt(self._sq / self._n)
        filled = self._filled
        self._sq = np.zeros(3)
        self._fill = self._filled = 0
        self._period.append((float(cc[0]), float(cc[1]), float(cc[2])))
        self._period_bad += filled > 0
        period: MeanComfortPeriod | None = None
        if len(self._period) == self._per:
            cols = np.array(self._period).T
            period = mean_comfort_period(cols[0], cols[1], cols[2],
                                         invalid_blocks=self._period_bad)
            self._period, self._period_bad = [], 0
        return ComfortBlock(t_start_ns=self._stamp(end_k - self._n), t_end_ns=self._stamp(end_k),
                            cc_x_mps2=float(cc[0]), cc_y_mps2=float(cc[1]),
                            cc_z_mps2=float(cc[2]), filled_samples=filled,
                            period_end=period is not None,
                            nmv=None if period is None else period.nmv,
                            nmv_class=None if period is None else period.nmv_class,
                            nvd=None if period is None else period.nvd,
                            period_reason=None if period is None else period.reason)
