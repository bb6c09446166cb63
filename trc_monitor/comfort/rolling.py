"""Rolling comfort indices over windows of a stream, and the same over a whole record.

Each window of ``window_s`` (default 5 s) is computed every ``hop_s`` (default 1 s) from one rFFT,
giving at once Sperling's W_z (paper eq. 7), the EN 12299 continuous comfort C_c (the 5 s RMS of
the Wb- or Wd-weighted acceleration) and the ISO 2631-1 weighted RMS (Wk or Wd). Why 5 s and
1 s: 5 s is the EN 12299 C_c interval and gives 0.2 Hz resolution, so the 0.5 Hz band edge is
resolved; 1 s keeps a segment of 40 m at 100 km/h (1.4 s) visible in the series while the FFT
cost stays at each sample entering five transforms.

:func:`rolling_comfort` (batch) and :class:`RollingComfort` (stream) share the resampling kernel
and :func:`~trc_monitor.comfort.spectral.weighted_mean_squares`, so they agree to rounding.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trc_monitor.base.enums import Detrend, Direction
from trc_monitor.base.errors import InputError
from trc_monitor.base.validate import choice, positive
from trc_monitor.comfort.frozen import maker
from trc_monitor.comfort.resample import (
    GridChunk,
    GridSettings,
    StreamCounters,
    UniformResampler,
    grid_time_ns,
    resample_uniform,
)
from trc_monitor.comfort.spectral import (
    DETRENDS,
    Weighting,
    spectral_plan,
    sperling_weighting,
    weighted_mean_squares,
)
from trc_monitor.comfort.sperling import (
    MIN_FS_HZ,
    MIN_WINDOW_S,
    wz_from_rms,
)
from trc_monitor.comfort.weighting import DIRECTIONS

_BLOCK = 256  # windows per FFT call in batch: bounds the memory of one call


def direction_weightings(direction: Direction) -> tuple[Weighting, ...]:
    """(Sperling, EN 12299 C_c, ISO 2631-1 a_w) weightings of one direction."""
    choice('direction', direction, DIRECTIONS)
    cc, iso = ('Wb', 'Wk') if direction == 'vertical' else ('Wd', 'Wd')
    return (sperling_weighting(direction), Weighting(kind='iso', curve=cc),
            Weighting(kind='iso', curve=iso))


@dataclass(frozen=True, kw_only=True)
class WindowSettings:
    """Window and hop of a rolling computation on a resampling grid (composed, not copied)."""

    grid: GridSettings
    window_s: float = 5.0
    hop_s: float = 1.0
    direction: Direction = 'vertical'
    detrend: Detrend = 'linear'

    def __post_init__(self) -> None:
        if not isinstance(self.grid, GridSettings):
            raise InputError(f'grid={self.grid!r} must be GridSettings')
        fs = self.fs_hz
        if fs < MIN_FS_HZ:
            raise InputError(f'fs_hz={self.fs_hz!r} must be >= {MIN_FS_HZ:g} Hz')
        positive('window_s', self.window_s)
        positive('hop_s', self.hop_s)
        if self.window_s < MIN_WINDOW_S:
            raise InputError(f'window_s={self.window_s!r} must be >= {MIN_WINDOW_S:g} s '
                             '(one period of the 0.5 Hz band edge)')
        for name, v in (('window_s', self.window_s), ('hop_s', self.hop_s)):
            if abs(v * fs - round(v * fs)) > 1e-6 * max(1.0, v * fs):
                raise InputError(f'{name}={v!r} is not a whole number of samples at '
                                 f'fs_hz={fs:g}')
        if self.hop_s > self.window_s:
            raise InputError(f'hop_s={self.hop_s!r} must be <= window_s={self.window_s!r}')
        choice('direction', self.direction, DIRECTIONS)
        choice('detrend', self.detrend, DETRENDS)

    @property
    def fs_hz(self) -> float:
        """The grid rate [Hz]."""
        return self.grid.fs_hz

    @property
    def window_n(self) -> int:
        """Samples in one window."""
        return int(round(self.window_s * self.fs_hz))

    @property
    def hop_n(self) -> int:
        """Samples between the starts of two windows."""
        return int(round(self.hop_s * self.fs_hz))



@dataclass(frozen=True, kw_only=True)
class WindowResult:
    """One window. Invalid windows carry ``None`` values and the reason, never a NaN."""

    t_start_ns: int
    t_end_ns: int
    valid: bool
    reason: str
    wz: float | None
    a_w_rms_mps2: float | None
    cc_mps2: float | None
    iso_aw_mps2: float | None


@dataclass(frozen=True, kw_only=True, eq=False)
class WindowSeries:
    """Columns of many windows (batch output). ``valid`` is the mask: invalid rows hold NaN in
    the value columns, and :meth:`records` turns them into ``None`` with their reason."""

    t_start_ns: NDArray[np.int64]
    t_end_ns: NDArray[np.int64]
    valid: NDArray[np.bool_]
    wz: NDArray[np.float64]
    a_w_rms_mps2: NDArray[np.float64]
    cc_mps2: NDArray[np.float64]
    iso_aw_mps2: NDArray[np.float64]

    def __len__(self) -> int:
        return int(self.valid.size)

    def records(self) -> list[WindowResult]:
        """One :class:`WindowResult` per row."""
        out = []
        cols = zip(self.t_start_ns.tolist(), self.t_end_ns.tolist(), self.valid.tolist(),
                   self.wz.tolist(), self.a_w_rms_mps2.tolist(), self.cc_mps2.tolist(),
                   self.iso_aw_mps2.tolist())
        for t0, t1, ok, wz, a, cc, iso in cols:
            if ok:
                out.append(WindowResult(t_start_ns=t0, t_end_ns=t1, valid=True, reason='',
                                        wz=wz, a_w_rms_mps2=a, cc_mps2=cc, iso_aw_mps2=iso))
            else:
                out.append(_gap_result(t0, t1))
        return out

    @staticmethod
    def concat(parts: list[WindowSeries]) -> WindowSeries:
        """Rows of several series, in order."""
        if not parts:
            e = np.empty(0)
            ei = np.empty(0, dtype=np.int64)
            return WindowSeries(t_start_ns=ei, t_end_ns=ei, valid=np.empty(0, dtype=bool),
                                wz=e, a_w_rms_mps2=e, cc_mps2=e, iso_aw_mps2=e)
        return WindowSeries(**{f: np.concatenate([getattr(p, f) for p in parts])
                               for f in WindowSeries.__dataclass_fields__})


def _series(ms: NDArray[np.float64], starts: NDArray[np.int64], gaps: NDArray[np.bool_],
            origin: int, s: WindowSettings) -> WindowSeries:
    p = s.grid.period_ns
    rms = np.sqrt(ms)
    rms[gaps] = np.nan
    return WindowSeries(
        t_start_ns=origin + np.round(starts * p).astype(np.int64),
        t_end_ns=origin + np.round((starts + s.window_n) * p).astype(np.int64),
        valid=~gaps, wz=np.asarray(wz_from_rms(rms[:, 0]), dtype=np.float64),
        a_w_rms_mps2=rms[:, 0], cc_mps2=rms[:, 1], iso_aw_mps2=rms[:, 2])


def _gap_series(t0: int, t1: int) -> WindowSeries:
    nan = np.array([np.nan])
    return WindowSeries(t_start_ns=np.array([t0]), t_end_ns=np.array([t1]),
                        valid=np.array([False]), wz=nan, a_w_rms_mps2=nan, cc_mps2=nan,
                        iso_aw_mps2=nan)


_window_result = maker(WindowResult)


def _gap_result(t0: int, t1: int) -> WindowResult:
    return WindowResult(t_start_ns=t0, t_end_ns=t1, valid=False, reason='gap', wz=None,
                        a_w_rms_mps2=None, cc_mps2=None, iso_aw_mps2=None)


def _window_block(windows: NDArray[np.float64], s: WindowSettings) -> NDArray[np.float64]:
    return weighted_mean_squares(windows, s.fs_hz, direction_weightings(s.direction),
                                 detrend_kind=s.detrend)


def rolling_comfort(t_ns: ArrayLike, x: ArrayLike, settings: WindowSettings) -> WindowSeries:
    """Every window of a whole record (batch). Equal to :class:`RollingComfort` fed the same data.

    Parameters
    ----------
    t_ns : array_like of int
        Sample stamps in integer nanoseconds (any order; duplicates keep their first sample).
    x : array_like
        Acceleration in m/s^2 along the chosen direction, gravity included or not.
    settings : WindowSettings
        Sample rate of the grid, window, hop, direction and gap limits.

    Returns
    -------
    WindowSeries
        One row per window, plus one invalid row for each hole longer than ``restart_gap_s``.
    """
    return rolling_comfort_grid(resample_uniform(t_ns, x, settings.grid), settings)


def rolling_comfort_grid(chunks: list[GridChunk], settings: WindowSettings) -> WindowSeries:
    """:func:`rolling_comfort` on chunks already resampled with ``settings.grid``."""
    s = settings
    parts: list[WindowSeries] = []
    last_end: int | None = None
    for chunk in chunks:
        if last_end is not None:
            parts.append(_gap_series(last_end, chunk.origin_ns))
        n = chunk.values.size
        if n >= s.window_n:
            starts = np.arange(0, n - s.window_n + 1, s.hop_n)
            view = np.lib.stride_tricks.sliding_window_view(chunk.values, s.window_n)
            gapc = np.r_[0, np.cumsum(chunk.gap)]
            for b in range(0, starts.size, _BLOCK):
                st = starts[b:b + _BLOCK]
                ms = _window_block(view[st], s)
                gaps = (gapc[st + s.window_n] - gapc[st]) > 0
                parts.append(_series(ms, st, gaps, chunk.origin_ns, s))
        last_end = grid_time_ns(chunk.origin_ns, n, s.grid.period_ns)
    return WindowSeries.concat(parts)


class RollingComfort:
    """Streaming rolling comfort: push stamped samples, get each window as it completes.

    The cost per sample is amortised O(1): a ring buffer of ``2 * window_n`` grid samples, moved
    once per ``window_n`` samples, and one rFFT of ``window_n`` per hop. Memory does not grow
    with the length of the stream. No clock is read: only the stamps count.
    """

    def __init__(self, settings: WindowSettings) -> None:
        self.settings = settings
        self.resampler = UniformResampler(settings.grid)
        n = settings.window_n
        self._ring(2 * n, n)
        self._end = 0          # fill level of the ring
        self._count = 0        # grid samples of the current piece seen so far
        self._last_gap = -1    # count of the piece's last gap sample (-1: none yet)
        self._piece = -1
        self._origin = 0
        self._last_end_ns: int | None = None
        self._spectral = spectral_plan(n, settings.fs_hz, direction_weightings(
            settings.direction), settings.detrend)
        self._n, self._h, self._p = n, settings.hop_n, settings.grid.period_ns
        # streams whose windows can share one transform and the element-wise steps
        sp = self._spectral
        self._batch_key = (n, self._p, id(sp.ramp), sp.ramp_norm, id(sp.ramp_spec))

    def _ring(self, size: int, n: int) -> None:
        """A ring of ``size`` grid samples (at least 2 n), and every window of it as read-only
        views: row i is the window starting at i."""
        self._buf = np.empty(size)
        self._gap = np.zeros(size, dtype=bool)
        self._buf_windows = np.lib.stride_tricks.as_strided(
            self._buf, shape=(size - n + 1, n), strides=(self._buf.strides[0],) * 2,
            writeable=False)
        self._gap_windows = np.lib.stride_tricks.as_strided(
            self._gap, shape=(size - n + 1, n), strides=(self._gap.strides[0],) * 2,
            writeable=False)

    @property
    def counters(self) -> StreamCounters:
        """Late and duplicate samples dropped, and grid restarts, so far."""
        return self.resampler.counters

    def next_window_end_ns(self) -> int | None:
        """Stamp of the last grid sample of the next window to complete (None before data).

        A caller that batches samples can hand them over as soon as one reaches this stamp
        (plus the resampler's ``reorder_s``), so windows are not delayed by the batching.
        """
        if self._piece < 0:
            return None
        n, h = self.settings.window_n, self.settings.hop_n
        e = n if self._count < n else n + ((self._count - n) // h + 1) * h
        return grid_time_ns(self._origin, e - 1, self.settings.grid.period_ns)

    def push(self, t_ns: ArrayLike, x: ArrayLike) -> list[WindowResult]:
        """Add samples (scalars or arrays); return the windows they completed."""
        return self._consume(self.resampler.push(t_ns, x))

    def flush(self) -> list[WindowResult]:
        """End of stream: release the samples held for reordering."""
        return self._consume(self.resampler.flush())

    def consume_grid(self, chunks: list[GridChunk]) -> list[WindowResult]:
        """Feed grid chunks from a resampler shared with other consumers."""
        return self._consume(chunks)

    def _consume(self, chunks: list[GridChunk]) -> list[WindowResult]:
        return consume_together([self], [chunks])[0]

    def _collect(self, chunks: list[GridChunk], rows: _Rows) -> list[WindowResult | _Group]:
        """The ring moved on by ``chunks``: gap records, and the groups of windows that each
        piece of at most ``window_n`` samples completed (copied into ``rows``), in stream
        order."""
        out: list[WindowResult | _Group] = []
        for c in chunks:
            if c.piece != self._piece:
                if self._piece >= 0 and self._last_end_ns is not None:
                    out.append(_gap_result(self._last_end_ns, c.origin_ns))
                self._piece, self._origin, self._count, self._end = c.piece, c.origin_ns, 0, 0
                self._last_gap = -1
            out += self._take(c.values, c.gap, rows)
            self._last_end_ns = grid_time_ns(self._origin, self._count, self._p)
        return out

    def _take(self, v: NDArray[np.float64], g: NDArray[np.bool_], rows: _Rows
              ) -> list[_Group]:
        """Add the samples of one chunk to the ring; the windows they complete, copied into
        the next rows of ``rows``, in groups: the windows completed by each piece of at most
        ``window_n`` samples of the chunk (the pieces that the stream takes one at a time, so
        one group per ``mean_squares`` call of the form before)."""
        n, h, m = self._n, self._h, v.size
        end = self._end
        if end + m > self._buf.size:
            keep = min(end, n)
            if keep + m > self._buf.size:                 # a larger chunk: a larger ring
                old_buf, old_gap = self._buf, self._gap
                self._ring(max(2 * n, keep + m), n)
                self._buf[:keep] = old_buf[end - keep:end]
                self._gap[:keep] = old_gap[end - keep:end]
            else:
                self._buf[:keep] = self._buf[end - keep:end]
                self._gap[:keep] = self._gap[end - keep:end]
            end = keep
        self._buf[end:end + m] = v
        self._gap[end:end + m] = g
        end += m
        self._end = end
        c0 = self._count
        last = self._count = c0 + m        # counts before and after the chunk
        if g.any():
            self._last_gap = c0 + int(np.flatnonzero(g)[-1])
        # windows end when the count reaches n + j*h
        if last < n:
            return []
        j0, j1 = max(0, -(-(c0 + 1 - n) // h)), (last - n) // h
        if j1 < j0:
            return []
        starts = np.arange(h * j0, h * j1 + 1, h, dtype=np.int64)  # in the count of the piece
        at = starts + (end - last)                                    # in the ring
        first_row = rows.take(self._buf_windows, at)  # copies of the windows, (k, n)
        if self._last_gap < h * j0:                   # no gap sample in any of these windows
            gaps = np.zeros(starts.size, dtype=bool)
        else:
            gaps = np.asarray(self._gap_windows[at].any(axis=1), dtype=bool)
        if m <= n:
            return [_Group(self, first_row, starts, gaps, self._origin)]
        # the piece of the chunk (n samples each) in which each window ends
        piece = ((starts + n - c0 - 1) // n).tolist()
        out, a = [], 0
        for b in range(1, len(piece) + 1):
            if b == len(piece) or piece[b] != piece[a]:
                out.append(_Group(self, first_row + a, starts[a:b], gaps[a:b], self._origin))
                a = b
        return out


class _Rows:
    """Windows of one length copied one after another into the rows of one array."""

    def __init__(self, capacity: int, n: int) -> None:
        self.buf = np.empty((max(capacity, 1), n))
        self.used = 0

    def take(self, windows: NDArray[np.float64], at: NDArray[np.int64]) -> int:
        """Copy ``windows[at]`` into the next rows; return the first row's index."""
        a, k = self.used, at.size
        if a + k > self.buf.shape[0]:                # beyond the estimate: grow
            grown = np.empty((2 * (a + k), self.buf.shape[1]))
            grown[:a] = self.buf[:a]
            self.buf = grown
        self.buf[a:a + k] = windows[at]
        self.used = a + k
        return a


class _Group:
    """Windows completed by one push of at most ``window_n`` samples (rows ``row`` to
    ``row + k`` of the batch): what one
    :meth:`~trc_monitor.comfort.spectral.SpectralPlan.mean_squares` call took before."""

    __slots__ = ('roll', 'row', 'k', 'starts', 'gaps', 'origin')

    def __init__(self, roll: RollingComfort, row: int, starts: NDArray[np.int64],
                 gaps: NDArray[np.bool_], origin: int) -> None:
        self.roll, self.row, self.k = roll, row, starts.size
        self.starts, self.gaps, self.origin = starts, gaps, origin


#: windows transformed in one rfft call at most (bounds the memory of a large push)
_BATCH_ROWS = 64


def consume_together(rolls: list[RollingComfort], chunk_lists: list[list[GridChunk]]
                     ) -> list[list[WindowResult]]:
    """``[roll.consume_grid(chunks) ...]`` of several streams at once, with the same records.

    Each stream's windows are grouped as its own ``consume_grid`` groups them (one group per
    push of at most ``window_n`` samples), and the products that go through BLAS (the
    detrend's ``windows @ ramp`` and the weights' ``spectrum @ weights``), whose rounding
    depends on the number of rows in the call, run group by group on the same rows as before.
    What is batched is computed row by row or element by element whatever the batch: the
    rFFTs of all the groups in one call (numpy's pocketfft transforms every row of a batch on
    its own, batches of four rows and more in its vectorised path, about twice as fast per
    window), and the element-wise steps (slope division, detrend, squares, square roots, W_z,
    stamps) over all the rows at once.
    """
    if len({r._batch_key for r in rolls}) > 1:
        return [consume_together([r], [ch])[0] for r, ch in zip(rolls, chunk_lists)]
    n, h = rolls[0]._n, rolls[0]._h
    seg = n * max(1, _BATCH_ROWS * h // n)     # a whole number of pieces of n samples
    if any(c.gap.size > seg for chs in chunk_lists for c in chs) or any(
            sum(c.gap.size for c in chs) > seg for chs in chunk_lists):
        # a long push (one long chunk, or many pieces after silences): in parts of whole
        # pieces, so the ring and the copies of the windows stay bounded (the pieces, and so
        # the groups, are those of the whole chunk)
        result = []
        for r, chs in zip(rolls, chunk_lists):
            recs: list[WindowResult] = []
            for c in chs:
                for a in range(0, c.gap.size, seg):
                    part = GridChunk(piece=c.piece, origin_ns=c.origin_ns, k0=c.k0 + a,
                                     values=c.values[a:a + seg], gap=c.gap[a:a + seg])
                    recs += consume_together([r], [[part]])[0]
            result.append(recs)
        return result
    # at most one window per hop of samples, plus one per piece of at most n samples
    bound = sum(c.gap.size // h + 2 * (-(-c.gap.size // n)) for chs in chunk_lists for c in chs)
    stack = _Rows(bound, n)
    items = [r._collect(ch, stack) for r, ch in zip(rolls, chunk_lists)]
    groups = [it for its in items for it in its if isinstance(it, _Group)]
    done: dict[int, list[WindowResult]] = {}
    i = 0
    while i < len(groups):
        batch: list[_Group] = []
        rows = 0
        while i < len(groups) and (not batch or rows + groups[i].k <= _BATCH_ROWS):
            batch.append(groups[i])
            rows += groups[i].k
            i += 1
        recs = _batch_records(batch, stack.buf)
        a = 0
        for g in batch:
            done[id(g)] = recs[a:a + g.k]
            a += g.k
    result = []
    for its in items:
        out: list[WindowResult] = []
        for it in its:
            if isinstance(it, _Group):
                out += done[id(it)]
            else:
                out.append(it)
        result.append(out)
    return result


def _batch_records(batch: list[_Group], buf: NDArray[np.float64]) -> list[WindowResult]:
    """The records of the windows of ``batch`` (consecutive groups of one window length, grid
    and ramp, their windows rows of ``buf``): per group what
    ``_window_records(plan.mean_squares(win), ...)`` gives."""
    one = len(batch) == 1
    wins = buf[batch[0].row:batch[-1].row + batch[-1].k]
    spec = np.fft.rfft(wins, axis=-1).view(np.float64)
    plan = batch[0].roll._spectral
    # the steps after the transform group by group (each group's rows stay in the cache from
    # one step to the next): the same operations on the same rows as mean_squares
    r0 = batch[0].row
    parts = []
    for g in batch:
        a = g.row - r0
        sg = spec[a:a + g.k]
        if plan.ramp is not None and plan.ramp_spec is not None:
            slope = (wins[a:a + g.k] @ plan.ramp) / plan.ramp_norm
            sg -= slope[..., None] * plan.ramp_spec
        np.multiply(sg, sg, out=sg)
        parts.append(np.asarray(sg @ g.roll._spectral.weights))
    if one:
        ms = parts[0]
        starts, gaps = batch[0].starts, batch[0].gaps
        origin: int | NDArray[np.int64] = batch[0].origin
    else:
        ms = np.concatenate(parts)
        starts = np.concatenate([g.starts for g in batch])
        gaps = np.concatenate([g.gaps for g in batch])
        origin = batch[0].origin
        if any(g.origin != origin for g in batch):      # a new piece within the batch
            origin = np.concatenate([np.full(g.starts.size, g.origin, dtype=np.int64)
                                     for g in batch])
    roll = batch[0].roll
    return _window_records(ms, starts, gaps, origin, roll._p, roll._n)


def _window_records(ms: NDArray[np.float64], starts: NDArray[np.int64],
                    gaps: NDArray[np.bool_], origin: int | NDArray[np.int64], period_ns: float,
                    window_n: int) -> list[WindowResult]:
    """``_series(ms, starts, gaps, origin, s).records()`` without the intermediate series: the
    same element-wise operations on the same arrays, so the same numbers."""
    rms = np.sqrt(ms)
    rms[gaps] = np.nan
    wz = np.asarray(wz_from_rms(rms[:, 0]), dtype=np.float64).tolist()
    # start and end stamps in one array: the same element-wise operations
    t0, t1 = (origin + np.round(np.stack((starts, starts + window_n)) * period_ns
                                ).astype(np.int64)).tolist()
    out = []
    for i, (bad, (a, cc, iso)) in enumerate(zip(gaps.tolist(), rms.tolist())):
        if bad:
            out.append(_gap_result(t0[i], t1[i]))
        else:
            out.append(_window_result(t_start_ns=t0[i], t_end_ns=t1[i], valid=True, reason='',
                                      wz=wz[i], a_w_rms_mps2=a, cc_mps2=cc, iso_aw_mps2=iso))
    return out
