"""Resampling of time-stamped samples onto a uniform grid, in batch and as a stream.

Stamps are integer nanoseconds (as rosbags and ROS give them). The grid of one continuous piece
starts at its first sample: ``t_k = origin_ns + k * 1e9/fs``. Grid values are linear
interpolations between the two input samples that bracket ``t_k``. A grid sample whose bracketing
input samples are further apart than ``max_gap_s`` is flagged as lying in a gap; a window that
contains one is reported invalid. A hole longer than ``restart_gap_s`` ends the piece: the next
sample starts a new grid, so an hour without data never fills memory with interpolated values.

The batch function and the stream call the same kernel (:func:`_grid_kernel`) on the same float
operations, so they give the same numbers for the same data. Several channels sampled at the
same stamps (the axes of one IMU) can go through one stream as rows
(:meth:`UniformResampler.push_rows`): the stamps are worked out once, and each row's grid values
are the same element-wise operations as for that channel alone, so the same numbers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trc_monitor.base.errors import InputError
from trc_monitor.base.validate import finite_array, non_negative, positive

NS_PER_S = 1_000_000_000
_BLOCK = 1 << 14


@dataclass(frozen=True, kw_only=True)
class GridSettings:
    """How samples are put on the grid (rates in Hz, durations in s)."""

    fs_hz: float
    max_gap_s: float = 0.05
    restart_gap_s: float = 10.0
    reorder_s: float = 0.05

    def __post_init__(self) -> None:
        positive('fs_hz', self.fs_hz)
        positive('max_gap_s', self.max_gap_s)
        positive('restart_gap_s', self.restart_gap_s)
        non_negative('reorder_s', self.reorder_s)
        if self.restart_gap_s < self.max_gap_s:
            raise InputError(f'restart_gap_s={self.restart_gap_s!r} must be >= '
                             f'max_gap_s={self.max_gap_s!r}')

    @property
    def period_ns(self) -> float:
        """The grid period [ns] (not rounded)."""
        return NS_PER_S / self.fs_hz


@dataclass(frozen=True, kw_only=True)
class GridChunk:
    """Consecutive grid samples ``k0 .. k0+len-1`` of continuous piece number ``piece``."""

    piece: int
    origin_ns: int
    k0: int
    values: NDArray[np.float64]
    gap: NDArray[np.bool_]


def grid_time_ns(origin_ns: int, k: int, period_ns: float) -> int:
    """Integer-ns stamp of grid sample ``k``."""
    return int(origin_ns + round(k * period_ns))


def _grid_kernel(
    off_ns: NDArray[np.float64], x: NDArray[np.float64], k_start: int, period_ns: float,
    max_gap_ns: float,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Grid samples ``k >= k_start`` with ``k * period <= off_ns[-1]``.

    ``off_ns`` are strictly increasing offsets from the piece origin; ``off_ns[0]`` is at or before
    the grid time of ``k_start`` (the previous sample, already used). A single sample brackets
    nothing, so it yields no grid sample yet. ``x`` has the samples along its last axis (one
    channel, or rows of channels: the values then have the rows too).
    """
    lead = x.shape[:-1]
    if off_ns.size < 2:
        return np.empty((*lead, 0)), np.empty(0, dtype=bool)
    n = off_ns.size
    k_end = _grid_count(float(off_ns[-1]), period_ns)
    if k_end <= k_start:
        return np.empty((*lead, 0)), np.empty(0, dtype=bool)
    vals = np.empty((*lead, k_end - k_start))
    gap = np.empty(k_end - k_start, dtype=bool)
    for a in range(1, n, _BLOCK):  # blocks keep the temporaries in cache
        b = min(a + _BLOCK, n)
        o, v = off_ns[a - 1:b], x[..., a - 1:b]
        c = np.maximum(_grid_counts(o, period_ns), k_start)
        if a == 1:
            c[0] = k_start  # a grid sample on off[0] itself is bracketed by (off[0], off[1])
        # grid samples c[i-1] <= k < c[i] lie in (o[i-1], o[i]]: interval i brackets them
        per = c[1:] - c[:-1]
        g = np.arange(c[0], c[-1], dtype=np.float64) * period_ns
        if c[-1] - c[0] == per.size and bool((per == 1).all()):
            # one grid sample per interval (stamps at the grid rate, in phase): interval i
            # brackets sample i - 1, so the gathers below are the arrays' ends (the same values)
            o0, x0, o1, x1 = o[:-1], v[..., :-1], o[1:], v[..., 1:]
        else:
            i = np.repeat(np.arange(1, o.size), per)
            im1 = i - 1
            o0, x0, o1, x1 = o.take(im1), v.take(im1, axis=-1), o.take(i), v.take(i, axis=-1)
        span = o1 - o0
        vals[..., c[0] - k_start:c[-1] - k_start] = x0 + (x1 - x0) * ((g - o0) / span)
        gap[c[0] - k_start:c[-1] - k_start] = span > max_gap_ns
    return vals, gap


def _grid_count(off_ns: float, period_ns: float) -> int:
    """:func:`_grid_counts` of one offset, in Python floats (the same IEEE operations)."""
    c = math.floor(off_ns / period_ns) + 1
    if (c - 1) * period_ns > off_ns:
        c -= 1
    if c * period_ns <= off_ns:
        c += 1
    return c


def _grid_counts(off_ns: NDArray[np.float64], period_ns: float) -> NDArray[np.int64]:
    """``#{k >= 0 : k * period_ns <= off}`` for each offset, exact in float arithmetic."""
    c = np.floor(off_ns / period_ns).astype(np.int64) + 1
    c[(c - 1) * period_ns > off_ns] -= 1
    c[c * period_ns <= off_ns] += 1
    return c


def _sorted_unique(t_ns: NDArray[np.int64], x: NDArray[np.float64]
                   ) -> tuple[NDArray[np.int64], NDArray[np.float64], int]:
    """Stable sort by stamp, keep the first of equal stamps; return the number dropped.

    ``x`` has the samples along its last axis."""
    if t_ns.size < 2 or bool(np.all(t_ns[1:] > t_ns[:-1])):
        return t_ns, x, 0
    order = np.argsort(t_ns, kind='stable')
    t, v = t_ns[order], x[..., order]
    keep = np.ones(t.size, dtype=bool)
    keep[1:] = t[1:] != t[:-1]
    return t[keep], v[..., keep], int(t.size - keep.sum())


def as_stamps(t_ns: ArrayLike, name: str = 't_ns') -> NDArray[np.int64]:
    """Validate integer-nanosecond stamps."""
    t = np.asarray(t_ns)
    if t.dtype.kind not in 'iu':
        raise InputError(f'{name} must be integer nanoseconds, got dtype {t.dtype}')
    return t.astype(np.int64, copy=False)


def resample_uniform(t_ns: ArrayLike, x: ArrayLike, settings: GridSettings) -> list[GridChunk]:
    """Batch resampling of a whole record: one :class:`GridChunk` per continuous piece.

    Samples are sorted by stamp and duplicate stamps keep their first sample, as the stream does.
    """
    t = as_stamps(t_ns)
    v = finite_array('x', x)
    if t.shape != v.shape or t.ndim != 1:
        raise InputError(f't_ns shape {t.shape} and x shape {v.shape} must be equal and 1-D')
    if t.size == 0:
        return []
    t, v, _ = _sorted_unique(t, v)
    cuts = np.flatnonzero(np.diff(t) > settings.restart_gap_s * NS_PER_S) + 1
    chunks = []
    for piece, (a, b) in enumerate(zip(np.r_[0, cuts], np.r_[cuts, t.size])):
        origin = int(t[a])
        off = (t[a:b] - origin).astype(np.float64)
        vals, gap = _grid_kernel(off, v[a:b], 0, settings.period_ns,
                                 settings.max_gap_s * NS_PER_S)
        chunks.append(GridChunk(piece=piece, origin_ns=origin, k0=0, values=vals, gap=gap))
    return chunks


@dataclass
class StreamCounters:
    """What the stream dropped, so that nothing is lost silently."""

    late: int = 0
    duplicate: int = 0
    restarts: int = 0


@dataclass
class UniformResampler:
    """Streaming counterpart of :func:`resample_uniform`.

    Samples may arrive jittered and out of order by up to ``reorder_s``: they are held that long
    (measured on the stamps, never on a clock) and sorted. A sample stamped more than
    ``reorder_s`` before one that arrived earlier is dropped and counted in ``counters.late``
    (so the grid is the same however the samples are batched); a repeated stamp is counted in
    ``counters.duplicate``.
    Memory is bounded by the samples of ``reorder_s``.
    """

    settings: GridSettings
    counters: StreamCounters = field(default_factory=StreamCounters)

    def __post_init__(self) -> None:
        self._pend_t = np.empty(0, dtype=np.int64)
        self._pend_x: NDArray[np.float64] | None = None    # (channels, held samples)
        self._newest: int | None = None
        self._piece = -1
        self._origin = 0
        self._prev_t = 0
        self._prev_x = np.zeros(0)
        self._k_next = 0

    def push(self, t_ns: ArrayLike, x: ArrayLike) -> list[GridChunk]:
        """Add samples; return the grid samples that became final."""
        t = np.atleast_1d(as_stamps(t_ns))
        v = np.atleast_1d(finite_array('x', x))
        if t.shape != v.shape:
            raise InputError(f't_ns shape {t.shape} and x shape {v.shape} must be equal')
        return [row_chunk(c, 0) for c in self.push_rows(t, v[None, :])]

    def push_rows(self, t: NDArray[np.int64], rows: NDArray[np.float64]) -> list[GridChunk]:
        """:meth:`push` of several channels at the same stamps: ``rows`` (channels, n).

        ``t`` must be 1-D int64 stamps and ``rows`` finite float64 (the caller validates); the
        chunks' values are (channels, m), row ``j`` the grid of channel ``j`` as :meth:`push`
        of that channel alone would give it (:func:`row_chunk`). A resampler keeps the number
        of channels of its first call.
        """
        if rows.ndim != 2 or rows.shape[1] != t.size:
            raise InputError(f'rows of shape {rows.shape} do not match {t.size} stamps')
        if self._pend_x is None:
            self._pend_x = np.empty((rows.shape[0], 0))
        elif rows.shape[0] != self._pend_x.shape[0]:
            raise InputError(f'{rows.shape[0]} channels pushed to a resampler of '
                             f'{self._pend_x.shape[0]}')
        if t.size == 0:
            return []
        v = rows
        # late: older by more than reorder_s than a stamp that arrived before it. Decided per
        # sample in arrival order, so the result does not depend on how samples are batched.
        reorder = round(self.settings.reorder_s * NS_PER_S)
        if bool((t[1:] >= t[:-1]).all()) and (self._newest is None
                                              or t[0] >= self._newest - reorder):
            newest = int(t[-1])     # in order and none late (each at or after all before it)
        else:
            head = np.array([t[0] if self._newest is None else self._newest], np.int64)
            seen = np.maximum.accumulate(np.concatenate((head, t[:-1])))
            late = t < seen - reorder
            if late.any():
                self.counters.late += int(np.count_nonzero(late))
                t, v = t[~late], v[:, ~late]
                if t.size == 0:
                    return []
            newest = int(t.max())
        self._newest = newest if self._newest is None else max(self._newest, newest)
        pt = np.concatenate((self._pend_t, t))
        px = np.concatenate((self._pend_x, v), axis=1)
        cut = self._newest - reorder
        if bool((pt[1:] >= pt[:-1]).all()):       # in order (the usual case): a prefix is ready
            k = int(pt.searchsorted(cut, side='right'))
            self._pend_t, self._pend_x = pt[k:], px[:, k:]
            return self._release(pt[:k], px[:, :k])
        ready = pt <= cut
        self._pend_t, self._pend_x = pt[~ready], px[:, ~ready]
        return self._release(pt[ready], px[:, ready])

    def flush(self) -> list[GridChunk]:
        """Release every held sample (end of stream)."""
        if self._pend_x is not None and self._pend_x.shape[0] != 1:
            raise InputError('flush() of a resampler of several channels: use flush_rows()')
        return [row_chunk(c, 0) for c in self.flush_rows()]

    def flush_rows(self) -> list[GridChunk]:
        """:meth:`flush` of a resampler fed by :meth:`push_rows` (values (channels, m))."""
        t, x = self._pend_t, self._pend_x
        if x is None:
            return []
        self._pend_t, self._pend_x = np.empty(0, dtype=np.int64), np.empty((x.shape[0], 0))
        return self._release(t, x)

    def _release(self, t: NDArray[np.int64], x: NDArray[np.float64]) -> list[GridChunk]:
        if t.size == 0:
            return []
        t, x, dup = _sorted_unique(t, x)
        self.counters.duplicate += dup
        out: list[GridChunk] = []
        if self._piece >= 0:                       # t is increasing: the old ones lead
            before = int(t.searchsorted(self._prev_t, side='left'))
            upto = int(t.searchsorted(self._prev_t, side='right'))
            self.counters.duplicate += upto - before
            self.counters.late += before
            t, x = t[upto:], x[:, upto:]
        if t.size == 0:
            return out
        restart_ns = self.settings.restart_gap_s * NS_PER_S
        i = 0
        if self._piece < 0:
            self._start_piece(int(t[0]), x[:, 0])
            i = 1
        while i < t.size:
            steps = np.empty(t.size - i, dtype=np.int64)
            steps[0] = t[i] - self._prev_t
            np.subtract(t[i + 1:], t[i:-1], out=steps[1:])
            big = np.flatnonzero(steps > restart_ns)
            if big.size and big[0] == 0:
                self.counters.restarts += 1
                self._start_piece(int(t[i]), x[:, i])
                i += 1
                continue
            b = i + int(big[0]) if big.size else t.size
            off = np.empty(b - i + 1)
            off[0] = self._prev_t - self._origin
            off[1:] = t[i:b] - self._origin
            xs = np.empty((x.shape[0], b - i + 1))
            xs[:, 0] = self._prev_x
            xs[:, 1:] = x[:, i:b]
            out.append(self._emit(off, xs))
            self._prev_t, self._prev_x = int(t[b - 1]), x[:, b - 1].copy()
            i = b
        return [c for c in out if c.values.shape[-1]]

    def _start_piece(self, t0: int, x0: NDArray[np.float64]) -> None:
        self._piece += 1
        self._origin, self._prev_t, self._prev_x, self._k_next = t0, t0, x0.copy(), 0

    def _emit(self, off: NDArray[np.float64], x: NDArray[np.float64]) -> GridChunk:
        vals, gap = _grid_kernel(off, x, self._k_next, self.settings.period_ns,
                                 self.settings.max_gap_s * NS_PER_S)
        chunk = GridChunk(piece=self._piece, origin_ns=self._origin, k0=self._k_next,
                          values=vals, gap=gap)
        self._k_next += vals.shape[-1]
        return chunk


def row_chunk(chunk: GridChunk, row: int) -> GridChunk:
    """Channel ``row`` of a chunk of :meth:`UniformResampler.push_rows` (its values 1-D)."""
    return GridChunk(piece=chunk.piece, origin_ns=chunk.origin_ns, k0=chunk.k0,
                     values=chunk.values[row], gap=chunk.gap)
