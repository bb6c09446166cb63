"""Comfort per stretch of track: the W_z of each traverse of a chainage interval.

This is the per-segment value of the paper's Figure 9 and Table 7: the Sperling index (eq. 7) of
the carbody acceleration recorded while the train was inside one segment. The computation is
told where the train is by position fixes ``(t_ns, chainage_m)``; it never reads a clock. A grid
sample's chainage is the linear interpolation between the two fixes around its stamp; samples
before the first fix or after the last have no position and are counted, not used. (Across a
pose that jumps, the monitor core gives one more fix 1 ns before the jump, where the train was
then: :class:`~trc_monitor.monitor.position.Fixes`.)

A traverse is one maximal run of consecutive grid samples inside the same interval, so a train
may cross segments in either direction. It is ``complete`` when the run was entered from, and
left to, a known position. It is invalid (``wz=None`` with a reason) when shorter than 2 s
(``'too_short'``: one period of the 0.5 Hz band edge), when it contains a gap (``'gap'``), or when
it exceeds ``max_traverse_s`` (``'too_long'``, a standing train; memory stays bounded).
"""
from __future__ import annotations

from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trc_monitor.base.columns import Columns
from trc_monitor.base.enums import Detrend, Direction
from trc_monitor.base.errors import InputError
from trc_monitor.base.interval import Interval
from trc_monitor.base.validate import choice, finite_array, positive
from trc_monitor.comfort.frozen import maker
from trc_monitor.comfort.resample import (
    GridChunk,
    GridSettings,
    UniformResampler,
    as_stamps,
    resample_uniform,
)
from trc_monitor.comfort.spectral import (
    DETRENDS,
    SpectralPlan,
    spectral_plan,
    sperling_weighting,
)
from trc_monitor.comfort.sperling import MIN_WINDOW_S, wz_from_rms
from trc_monitor.comfort.weighting import DIRECTIONS

UNKNOWN = -2   # no position for this sample
#: how long grid samples wait for a position fix [s]; the oldest beyond it are dropped
MAX_PENDING_S = 5.0
#: how far back from the newest position fix the fixes are kept [s]: an IMU sample stamped
#: further behind the odometry has no position, so memory stays bounded while the IMU is
#: silent (600 s at 50 Hz: 30 000 fixes, 0.5 MB; a replay cuts its slices so that it agrees
#: with the node here too: :class:`~trc_monitor.app.slicing.NodeOrder`)
MAX_FIX_AGE_S = 600.0
#: the largest ``max_pending_s`` and ``max_fix_age_s`` an accumulator takes [s]: 1e9 s (32
#: years) is longer than any recording (the batch :func:`segment_comfort` waits that long,
#: its memory bounded by its record) and its ns fit an int64 (292 years)
WAIT_BOUND_S = 1e9
#: traverses up to this many samples keep their spectral plan (16 at most, about 0.2 MB each)
_PLAN_KEEP_N = 8192
OUTSIDE = -1   # a known position outside every interval
_EMPTY_INDEX = np.empty(0, np.int64)
_min, _max = np.minimum.reduce, np.maximum.reduce


@dataclass(frozen=True, kw_only=True)
class TraverseSettings:
    """Grid and limits of a per-distance computation."""

    grid: GridSettings
    direction: Direction = 'vertical'
    detrend: Detrend = 'linear'
    min_traverse_s: float = MIN_WINDOW_S
    max_traverse_s: float = 600.0

    def __post_init__(self) -> None:
        if not isinstance(self.grid, GridSettings):
            raise InputError(f'grid={self.grid!r} must be GridSettings')
        choice('direction', self.direction, DIRECTIONS)
        choice('detrend', self.detrend, DETRENDS)
        if positive('min_traverse_s', self.min_traverse_s) < MIN_WINDOW_S:
            raise InputError(f'min_traverse_s={self.min_traverse_s!r} must be >= '
                             f'{MIN_WINDOW_S:g} s')
        if positive('max_traverse_s', self.max_traverse_s) < self.min_traverse_s:
            raise InputError(f'max_traverse_s={self.max_traverse_s!r} must be >= '
                             f'min_traverse_s={self.min_traverse_s!r}')

    @property
    def fs_hz(self) -> float:
        """The grid rate [Hz]."""
        return self.grid.fs_hz


@dataclass(frozen=True, kw_only=True)
class TraverseResult:
    """One traverse of one interval."""

    segment_id: str
    t_start_ns: int
    t_end_ns: int
    entry_chainage_m: float
    exit_chainage_m: float
    n_samples: int
    complete: bool
    valid: bool
    reason: str
    wz: float | None
    a_w_rms_mps2: float | None


_traverse_result = maker(TraverseResult)


class _Intervals:
    def __init__(self, intervals: list[Interval]) -> None:
        if not intervals:
            raise InputError('intervals is empty: give at least one segment')
        order = sorted(intervals, key=lambda i: i.start_m)
        for a, b in zip(order, order[1:]):
            if b.start_m < a.end_m:
                raise InputError(f'segments {a.segment_id!r} and {b.segment_id!r} overlap: '
                                 f'{b.start_m!r} < {a.end_m!r}')
        self.items = order
        self.starts = np.array([i.start_m for i in order])
        self.ends = np.array([i.end_m for i in order])
        # start, end, start, end, ... (non-decreasing: the intervals do not overlap and each
        # ends after it starts): a chainage is inside interval i exactly when the number of
        # these edges at or below it is 2 i + 1
        self._edges = np.stack((self.starts, self.ends), axis=1).reshape(-1)

    def index(self, chainage_m: NDArray[np.float64]) -> NDArray[np.int64]:
        pos = np.searchsorted(self._edges, chainage_m, side='right')
        return np.where(pos & 1, pos >> 1, OUTSIDE).astype(np.int64)

    def index_one(self, chainage_m: NDArray[np.float64]) -> int | None:
        """The one :meth:`index` of every element of ``chainage_m`` when they all lie between
        the same two edges, else None (then look each up; the usual case: a chunk within one
        interval, or in one gap between intervals).

        The search is monotonic in the chainage, so the elements share the smallest's and the
        largest's position among the edges exactly when those two do (a NaN fails the test).
        """
        if not chainage_m.size:
            return None
        lo, hi = _min(chainage_m), _max(chainage_m)
        if not lo <= hi:
            return None
        p0, p1 = self._edges.searchsorted((lo, hi), side='right').tolist()
        if p0 != p1:
            return None
        return p0 >> 1 if p0 & 1 else OUTSIDE

    def index_by_starts(self, chainage_m: NDArray[np.float64]) -> NDArray[np.int64]:
        """The form of :meth:`index` before issue 18 (for the tests)."""
        idx = np.searchsorted(self.starts, chainage_m, side='right') - 1
        inside = (idx >= 0) & (chainage_m < self.ends[np.maximum(idx, 0)])
        return np.where(inside, idx, OUTSIDE).astype(np.int64)


@dataclass
class _Run:
    idx: int
    piece: int
    entered: bool
    t_start_ns: int
    entry_m: float
    parts: list[NDArray[np.float64]] = field(default_factory=list)
    n: int = 0
    gap: bool = False
    overflow: bool = False
    t_last_ns: int = 0
    exit_m: float = 0.0


class SegmentAccumulator:
    """Streaming per-interval comfort. Feed grid chunks and position fixes; get traverses.

    Grid samples wait until a fix at or after their stamp arrives (about one odometry period),
    then get their chainage. Memory is bounded by ``max_traverse_s`` of samples per open run,
    plus the samples waiting for a fix (at most ``max_pending_s``, beyond which the oldest are
    counted in ``no_position`` and dropped), plus the fixes of the last ``max_fix_age_s``
    (a sample stamped before the oldest of those has no position, counted the same way).
    """

    def __init__(self, intervals: list[Interval], settings: TraverseSettings, *,
                 max_pending_s: float = MAX_PENDING_S,
                 max_fix_age_s: float = MAX_FIX_AGE_S) -> None:
        self.settings = settings
        self._iv = _Intervals(intervals)
        self._p = settings.grid.period_ns
        self._max_n = int(round(settings.max_traverse_s * settings.fs_hz))
        pending_s = positive('max_pending_s', max_pending_s)
        age_s = positive('max_fix_age_s', max_fix_age_s)
        for name, v in (('max_pending_s', pending_s), ('max_fix_age_s', age_s)):
            if v > WAIT_BOUND_S:
                raise InputError(f'{name}={v!r} must be <= {WAIT_BOUND_S:g} s')
        self._max_pending = int(round(pending_s * settings.fs_hz))
        self._max_fix_age_ns = int(round(age_s * 1e9))
        # the fixes kept, in buffers that grow by doubling (a push copies only its own fixes)
        self._fixes = Columns(np.int64, np.float64)
        self._fix_t, self._fix_c = self._fixes.views()
        # the samples waiting for a fix, as chunks, and how many (a queue: the oldest leave
        # first, and the count is kept, not summed: a chunk per sample may wait, 3200 of them)
        self._pending: deque[tuple[NDArray[np.int64], NDArray[np.float64],
                                   NDArray[np.bool_], int]] = deque()
        self._pending_n = 0
        self._run: _Run | None = None
        self._prev: tuple[int, int] | None = None   # (piece, idx) of the last sample placed
        self._prev_t_ns, self._prev_c = 0, 0.0       # and its stamp and chainage
        self._first_fix_ns: int | None = None
        #: samples before this stamp have no position: the fixes before it were dropped by the
        #: age bound of :meth:`_add_fixes` (None: not yet)
        self._known_from_ns: int | None = None
        self._placed_until: int | None = None
        self._weighting = (sperling_weighting(settings.direction),)
        self._plans: dict[int, SpectralPlan] = {}
        self.no_position = 0
        self.late_fixes = 0

    @property
    def open_since_ns(self) -> int | None:
        """The first stamp of the traverse still open (None when none is)."""
        return None if self._run is None else self._run.t_start_ns

    @property
    def waiting_since_ns(self) -> int | None:
        """The stamp of the oldest sample waiting for a fix (None when none waits)."""
        return int(self._pending[0][0][0]) if self._pending else None

    def push_position(self, t_ns: ArrayLike, chainage_m: ArrayLike) -> list[TraverseResult]:
        """Add position fixes (increasing stamps; an older one is counted and dropped)."""
        t = np.atleast_1d(as_stamps(t_ns, 'position t_ns'))
        c = np.atleast_1d(finite_array('chainage_m', chainage_m))
        if t.shape != c.shape:
            raise InputError(f'position t_ns shape {t.shape} != chainage_m shape {c.shape}')
        # kept: later than every stamp before it (a dropped one is at or before one of those)
        last = int(self._fix_t[-1]) if self._fix_t.size else np.iinfo(np.int64).min
        if t.size == 1 and self._fix_t.size and int(t[0]) > last:
            self._fixes.append_one(int(t[0]), float(c[0]))     # the live node's one fix
            self._bound()
            return self._drain(final=False)
        if t.size and self._fix_t.size and t[0] > last and bool((t[1:] > t[:-1]).all()):
            # the usual case: each fix later than all before it, every one kept
            self._add_fixes(t, c)
            return self._drain(final=False)
        before = np.maximum.accumulate(np.concatenate((np.array([last], np.int64), t[:-1])))
        keep = t > before
        if not self._fix_t.size and t.size:
            keep[0] = True
        self.late_fixes += int((~keep).sum())
        if self._first_fix_ns is None and keep.any():
            self._first_fix_ns = int(t[keep][0])
        self._add_fixes(t[keep], c[keep])
        return self._drain(final=False)

    def _add_fixes(self, t: NDArray[np.int64], c: NDArray[np.float64]) -> None:
        """Keep new fixes, and no fix older than ``max_fix_age_s`` before the newest (the last
        one at or before that kept): while the IMU is silent, fixes would otherwise pile up.
        A sample stamped before the oldest fix kept then has no position (see :meth:`_drain`).
        """
        self._fixes.append(t, c)
        self._bound()

    def _bound(self) -> None:
        """Take the views again, and cut the fixes to ``max_fix_age_s`` (:meth:`_add_fixes`)."""
        self._fix_t, self._fix_c = self._fixes.views()
        n = self._fix_t.size
        if n > 2 and int(self._fix_t[0]) < int(self._fix_t[-1]) - self._max_fix_age_ns:
            cut = int(np.searchsorted(self._fix_t, int(self._fix_t[-1]) - self._max_fix_age_ns,
                                      side='right')) - 1
            cut = min(cut, n - 2)
            if cut > 0:
                self._keep_fixes_from(cut)
                self._known_from_ns = int(self._fix_t[0])

    def _keep_fixes_from(self, j: int) -> None:
        self._fixes.drop(j)
        self._fix_t, self._fix_c = self._fixes.views()

    def consume_grid(self, chunks: list[GridChunk]) -> list[TraverseResult]:
        """Add grid samples from a resampler."""
        for ch in chunks:
            # integer-ns stamps (grid_time_ns): compared with the fixes' stamps exactly,
            # whatever fix the offsets are taken from
            tk = ch.origin_ns + np.round(
                np.arange(ch.k0, ch.k0 + ch.values.size) * self._p).astype(np.int64)
            self._pending.append((tk, ch.values, ch.gap, ch.piece))
            self._pending_n += tk.size
        out = self._drain(final=False)
        # the oldest samples beyond the wait are dropped one by one, so the samples kept are
        # the newest ``max_pending_s`` whatever the sizes of the chunks (the node's and a
        # replay's differ)
        excess = self._pending_n - self._max_pending
        while excess > 0 and self._pending:
            tk, v, g, piece = self._pending[0]
            if tk.size <= excess:
                self._pending.popleft()
                gone = tk.size
            else:
                self._pending[0] = (tk[excess:], v[excess:], g[excess:], piece)
                gone = excess
            self._pending_n -= gone
            self.no_position += gone
            excess -= gone
        return out

    def finish(self) -> list[TraverseResult]:
        """End of stream: samples after the last fix have no position; close the open run."""
        out = self._drain(final=True)
        if self._run is not None:
            out.append(self._close(exited=False))
        return out

    def _drain(self, *, final: bool) -> list[TraverseResult]:
        out: list[TraverseResult] = []
        fix_t, fix_c = self._fix_t, self._fix_c
        if not fix_t.size:
            if final:
                self.no_position += self._pending_n
                self._pending.clear()
                self._pending_n = 0
            return out
        first = int(fix_t[0]) if self._first_fix_ns is None else self._first_fix_ns
        if self._known_from_ns is not None:
            first = max(first, self._known_from_ns)
        last = int(fix_t[-1])
        while self._pending:
            tk, v, g, piece = self._pending[0]      # increasing stamps: the ready ones lead
            if tk[-1] > last and not final:
                n = int(tk.searchsorted(last, side='right'))
                if n == 0:
                    break
                self._pending[0] = (tk[n:], v[n:], g[n:], piece)
                tk, v, g = tk[:n], v[:n], g[:n]
            else:
                self._pending.popleft()
            self._pending_n -= tk.size
            # the fixes around these samples only (the last at or before the first sample to
            # the first at or after the last one): the same interpolation as over all the
            # fixes, since stamps relative to any fix within 104 days are exact doubles
            lo = max(int(fix_t.searchsorted(tk[0], side='right')) - 1, 0)
            hi = int(fix_t.searchsorted(tk[-1], side='left')) + 1
            base = int(fix_t[lo])
            ch = np.interp((tk - base).astype(np.float64),
                           (fix_t[lo:hi] - base).astype(np.float64), fix_c[lo:hi])
            unknown = 0
            if tk[0] < first or tk[-1] > last:
                idx = self._iv.index(ch)
                far = (tk < first) | (tk > last)
                idx[far] = UNKNOWN
                unknown = int(np.count_nonzero(far))
                one = None
            else:
                one = self._iv.index_one(ch)
                idx = self._iv.index(ch) if one is None else _EMPTY_INDEX
            out.extend(self._place(tk, v, g, piece, ch, idx, unknown, one))
            self._placed_until = int(tk[-1])
        # keep only the fixes still needed: from the last one at or before the last placed sample
        if self._placed_until is not None and fix_t.size > 2:
            j = int(np.searchsorted(fix_t, self._placed_until, side='right')) - 1
            if j > 0:
                self._keep_fixes_from(j)
        return out

    def _place(self, tk: NDArray[np.int64], v: NDArray[np.float64], g: NDArray[np.bool_],
               piece: int, ch: NDArray[np.float64], idx: NDArray[np.int64],
               unknown: int, one: int | None = None) -> list[TraverseResult]:
        """Samples into runs; ``unknown`` of them have no position (``idx == UNKNOWN``).

        ``one``: the index of every sample when they share one (then ``idx`` is not read):
        one run, its values taken from the ends of the arrays (the same floats)."""
        out: list[TraverseResult] = []
        self.no_position += unknown
        any_gap = bool(g.any())
        if one is not None:
            runs: Iterable[tuple[int, int, int, float, float, float, float]] = (
                (0, tk.size - 1, one, int(tk[0]), int(tk[-1]), float(ch[0]),
                 float(ch[-1])),)
        else:
            cuts = np.flatnonzero(idx[1:] != idx[:-1]) + 1
            first = np.empty(cuts.size + 1, dtype=np.intp)  # the runs' first and last samples
            first[0] = 0
            first[1:] = cuts
            last = np.empty_like(first)
            last[:-1] = cuts - 1
            last[-1] = idx.size - 1
            # the values each run needs, as Python numbers in one step (the same floats)
            runs = zip(first.tolist(), last.tolist(), idx[first].tolist(), tk[first].tolist(),
                       tk[last].tolist(), ch[first].tolist(), ch[last].tolist())
        for a, b1, k, t_a, t_b, c_a, c_b in runs:
            b = b1 + 1
            run = self._run
            if run is not None and (run.piece != piece or run.idx != k):
                same_piece = run.piece == piece
                out.append(self._close(exited=same_piece and k != UNKNOWN))
                run = None
            prev = self._prev
            if prev is not None and prev[0] != piece:
                # a new piece of the grid (a restart after a silence): the segments the fixes
                # crossed while no sample came
                out.extend(self._crossed(self._prev_t_ns, prev[1], self._prev_c, int(t_a), k,
                                         float(c_a)))
            if k >= 0 and run is None:
                entered = prev is not None and prev[0] == piece and prev[1] != UNKNOWN
                run = self._run = _Run(idx=k, piece=piece, entered=entered,
                                       t_start_ns=int(round(t_a)), entry_m=c_a)
            if run is not None:
                take = min(b - a, self._max_n - run.n)
                if take < b - a:
                    run.overflow = True
                if take > 0:
                    run.parts.append(v[a:a + take])
                    if any_gap and not run.gap:
                        run.gap = bool(g[a:a + take].any())
                run.n += take
                run.t_last_ns = int(round(t_b))
                run.exit_m = c_b
            self._prev = (piece, k)
            self._prev_t_ns, self._prev_c = int(t_b), float(c_b)
        return out

    def _crossed(self, t0_ns: int, k0: int, c0: float, t1_ns: int, k1: int,
                 c1: float) -> list[TraverseResult]:
        """The intervals the train went through between two samples of different grid pieces
        (a silence longer than the restart gap), without the ones those samples lie in: one
        invalid traverse each (``'gap'``, no sample), as a shorter silence, whose hole is
        filled on the grid, leaves one.

        The path is the last sample before (``t0``, ``c0`` in interval ``k0``), the fixes
        stamped between, and the first sample after; between two points the train is taken
        to move on the line through them, so an interval crossed between two fixes counts,
        entered and left where the line meets its ends. Two points 1 ns apart are a jump of
        the pose (:class:`~trc_monitor.monitor.position.Fixes`), not travel. A sample without
        a position, or fixes dropped by ``max_fix_age_s``, leave that end of the path
        unknown: the interval there is not ``complete``.
        """
        a = int(self._fix_t.searchsorted(t0_ns, side='right'))
        b = int(self._fix_t.searchsorted(t1_ns, side='left'))
        ts: list[int] = self._fix_t[a:b].tolist()
        cs: list[float] = self._fix_c[a:b].tolist()
        known0 = k0 != UNKNOWN and (self._known_from_ns is None or self._known_from_ns <= t0_ns)
        if known0:
            ts.insert(0, t0_ns)
            cs.insert(0, c0)
        if k1 != UNKNOWN:
            ts.append(t1_ns)
            cs.append(c1)
        if not ts:
            return []
        iv = self._iv
        edges = np.union1d(iv.starts, iv.ends)
        # visits: [interval, t in, chainage in, t out, chainage out]
        visits: list[list[float]] = [[float(iv.index(np.array([cs[0]]))[0]), ts[0], cs[0],
                                      ts[0], cs[0]]]
        for i in range(len(ts) - 1):
            ta, tb, ca, cb = ts[i], ts[i + 1], cs[i], cs[i + 1]
            if tb - ta > 1 and ca != cb:
                lo, hi = min(ca, cb), max(ca, cb)
                cross = edges[(edges > lo) & (edges < hi)]
                for x in (cross if cb > ca else cross[::-1]).tolist():
                    tx = ta + int(round((x - ca) / (cb - ca) * (tb - ta)))
                    after = x if cb > ca else float(np.nextafter(x, -np.inf))
                    k = int(iv.index(np.array([after]))[0])
                    visits[-1][3:] = [tx, x]
                    visits.append([float(k), tx, x, tx, x])
            k = int(iv.index(np.array([cb]))[0])
            if k != visits[-1][0]:           # a jump, or a point on an interval's end
                visits[-1][3:] = [tb, cb]
                visits.append([float(k), tb, cb, tb, cb])
            else:
                visits[-1][3:] = [tb, cb]
        out = []
        last = len(visits) - 1
        for n, (kv, t_in, c_in, t_out, c_out) in enumerate(visits):
            k = int(kv)
            if k < 0 or (n == 0 and k0 != UNKNOWN and k == k0) or (
                    n == last and k1 != UNKNOWN and k == k1):
                continue
            out.append(_traverse_result(
                segment_id=iv.items[k].segment_id, t_start_ns=int(t_in), t_end_ns=int(t_out),
                entry_chainage_m=float(c_in), exit_chainage_m=float(c_out), n_samples=0,
                complete=(n > 0 or known0) and (n < last or k1 != UNKNOWN), valid=False,
                reason='gap', wz=None, a_w_rms_mps2=None))
        return out

    def _close(self, *, exited: bool) -> TraverseResult:
        run = self._run
        assert run is not None
        self._run = None
        s = self.settings
        seg = self._iv.items[run.idx]
        reason = ''
        if run.overflow:
            reason = 'too_long'
        elif run.gap:
            reason = 'gap'
        elif run.n < int(np.ceil(s.min_traverse_s * s.fs_hz - 1e-9)):
            reason = 'too_short'
        wz = a = None
        if not reason:
            x = np.concatenate(run.parts)
            plan = self._plans.get(x.size)
            if plan is None:        # weighted_mean_squares's plan, kept for a few short lengths
                plan = spectral_plan(x.size, s.fs_hz, self._weighting, s.detrend)
                if x.size <= _PLAN_KEEP_N:
                    if len(self._plans) >= 16:
                        self._plans.pop(next(iter(self._plans)))
                    self._plans[x.size] = plan
            ms = plan.mean_squares(x[None, :])
            a = float(np.sqrt(ms[0, 0]))
            wz = float(wz_from_rms(a))
        return _traverse_result(
            segment_id=seg.segment_id, t_start_ns=run.t_start_ns,
            t_end_ns=run.t_last_ns + int(round(self._p)), entry_chainage_m=run.entry_m,
            exit_chainage_m=run.exit_m, n_samples=run.n, complete=run.entered and exited,
            valid=not reason, reason=reason, wz=wz, a_w_rms_mps2=a)


def segment_comfort(t_ns: ArrayLike, x: ArrayLike, pos_t_ns: ArrayLike, chainage_m: ArrayLike,
                    intervals: list[Interval], settings: TraverseSettings
                    ) -> list[TraverseResult]:
    """Per-traverse W_z of a whole record (batch), the same as :class:`SegmentAccumulator`.

    Parameters
    ----------
    t_ns, x : array_like
        Acceleration samples (integer ns, m/s^2).
    pos_t_ns, chainage_m : array_like
        Position fixes (integer ns, increasing; chainage in m).
    intervals : list of Interval
        Non-overlapping stretches of track.
    settings : TraverseSettings
        Grid rate, direction and limits.
    """
    acc = SegmentAccumulator(intervals, settings, max_pending_s=WAIT_BOUND_S,
                             max_fix_age_s=WAIT_BOUND_S)
    out = acc.push_position(pos_t_ns, chainage_m)
    out += acc.consume_grid(resample_uniform(t_ns, x, settings.grid))
    return out + acc.finish()


class DistanceComfort:
    """Convenience stream: raw samples and fixes in, traverses out (own resampler).

    As a stream it keeps what a stream keeps (:class:`SegmentAccumulator`): samples wait at
    most ``max_pending_s`` for a fix, and fixes are kept ``max_fix_age_s`` back from the newest.
    A whole record pushed fixes first needs both as long as the record (or
    :func:`segment_comfort`, which sets them so).
    """

    def __init__(self, intervals: list[Interval], settings: TraverseSettings, *,
                 max_pending_s: float = MAX_PENDING_S,
                 max_fix_age_s: float = MAX_FIX_AGE_S) -> None:
        self.resampler = UniformResampler(settings.grid)
        self.accumulator = SegmentAccumulator(intervals, settings, max_pending_s=max_pending_s,
                                              max_fix_age_s=max_fix_age_s)

    def push(self, t_ns: ArrayLike, x: ArrayLike) -> list[TraverseResult]:
        """Accelerations ``x`` at stamps ``t_ns`` in; the traverses they complete out."""
        return self.accumulator.consume_grid(self.resampler.push(t_ns, x))

    def push_position(self, t_ns: ArrayLike, chainage_m: ArrayLike) -> list[TraverseResult]:
        """Chainage fixes in; the traverses they complete out."""
        return self.accumulator.push_position(t_ns, chainage_m)

    def finish(self) -> list[TraverseResult]:
        """End of data: the samples held and the traverses still open."""
        return self.accumulator.consume_grid(self.resampler.flush()) + self.accumulator.finish()


__all__ = ['TraverseSettings', 'TraverseResult', 'SegmentAccumulator',
           'segment_comfort', 'DistanceComfort']
