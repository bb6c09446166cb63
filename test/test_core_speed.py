"""The monitor core's faster paths (issue 18) against the forms they replaced.

Each reference below is the previous implementation (loop per bucket, per window or per axis),
kept here: the fast code must give the same numbers, exactly unless a bound is stated.
"""
import math
from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from trc_monitor.monitor.rawstats import RawStats


class LoopRawStats:
    """The bucket statistics before issue 18: a deque of lists, one loop step per bucket."""

    def __init__(self, *, bucket_s: float = 0.1, keep_s: float = 30.0) -> None:
        self._b = int(bucket_s * 1e9)
        self._keep = int(keep_s / bucket_s)
        self._buckets: deque[list[float]] = deque()   # [index, n, sum, sumsq, nonfinite]

    def add(self, t_ns: NDArray[np.int64], x: NDArray[np.float64], nonfinite_t_ns:
            NDArray[np.int64]) -> None:
        """Count samples ``x`` at ``t_ns`` and the stamps of non-finite samples."""
        for ts, vals in ((t_ns, x), (nonfinite_t_ns, None)):
            if ts.size == 0:
                continue
            keys, inv = np.unique(ts // self._b, return_inverse=True)
            count = np.bincount(inv, minlength=keys.size)
            if vals is None:
                for k, c in zip(keys.tolist(), count.tolist()):
                    self._bucket(k)[4] += c
                continue
            total = np.bincount(inv, weights=vals, minlength=keys.size)
            square = np.bincount(inv, weights=vals * vals, minlength=keys.size)
            for k, c, a, q in zip(keys.tolist(), count.tolist(), total.tolist(),
                                  square.tolist()):
                b = self._bucket(k)
                b[1] += c
                b[2] += a
                b[3] += q
        while len(self._buckets) > self._keep:
            self._buckets.popleft()

    def _bucket(self, k: int) -> list[float]:
        for b in reversed(self._buckets):
            if b[0] == k:
                return b
            if b[0] < k:
                break
        new = [float(k), 0.0, 0.0, 0.0, 0.0]
        self._buckets.append(new)
        if len(self._buckets) > 1 and self._buckets[-2][0] > k:   # out of order: keep sorted
            self._buckets = deque(sorted(self._buckets, key=lambda b: b[0]))
        return new

    def window(self, t0_ns: int, t1_ns: int) -> tuple[int, float, float, int]:
        """(n, mean, std, nonfinite) of the buckets inside [t0, t1)."""
        k0, k1 = t0_ns // self._b, (t1_ns - 1) // self._b
        n = s = ss = bad = 0.0
        for b in reversed(self._buckets):          # sorted by key; windows are recent
            if b[0] < k0:
                break
            if b[0] <= k1:
                n, s, ss, bad = n + b[1], s + b[2], ss + b[3], bad + b[4]
        if n == 0:
            return 0, math.nan, math.nan, int(bad)
        mean = s / n
        return int(n), mean, math.sqrt(max(ss / n - mean * mean, 0.0)), int(bad)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), pushes=st.integers(1, 12), shuffle=st.booleans())
def test_raw_stats_equal_the_bucket_loop(seed, pushes, shuffle):
    rng = np.random.default_rng(seed)
    fast, slow = RawStats(keep_s=3.0), LoopRawStats(keep_s=3.0)
    t = np.cumsum(rng.integers(1, 40_000_000, size=400 * pushes)) + 10 ** 18
    if shuffle:                          # late samples: buckets made out of order, and evicted
        t = t[np.argsort(t + rng.integers(0, 2 * 10 ** 9, t.size), kind='stable')]
    x = rng.normal(0.0, 0.2, t.size) + rng.choice([0.0, 3.0], t.size, p=[0.9, 0.1])
    bad = rng.random(t.size) < 0.02
    for part in np.array_split(np.arange(t.size), pushes):
        good, nonfinite = part[~bad[part]], part[bad[part]]
        fast.add(t[good], x[good], t[nonfinite])
        slow.add(t[good], x[good], t[nonfinite])
        end = int(t[part].max())
        for t0 in (end - 5 * 10 ** 9, end - 10 ** 9, end - 10 ** 8, end + 10 ** 9):
            got, want = fast.window(t0, end), slow.window(t0, end)
            assert got[0] == want[0] and got[3] == want[3]
            if want[0] == 0:
                assert math.isnan(got[1]) and math.isnan(got[2])
            else:
                assert got == want


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), sorted_=st.booleans(), n=st.integers(1, 300))
def test_bucket_keys_equal_np_unique(seed, sorted_, n):
    from trc_monitor.monitor.rawstats import _keys
    k = np.random.default_rng(seed).integers(-5, 40, n)
    if sorted_:
        k = np.sort(k)
    keys, inv = _keys(k)
    want_keys, want_inv = np.unique(k, return_inverse=True)
    assert np.array_equal(keys, want_keys) and np.array_equal(inv, want_inv.reshape(-1))


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), pushes=st.integers(1, 6))
def test_late_fixes_are_dropped_as_one_fix_after_another(seed, pushes):
    """SegmentAccumulator.push_position keeps a fix only when later than every fix before it."""
    from trc_monitor.base.interval import Interval
    from trc_monitor.comfort.distance import SegmentAccumulator, TraverseSettings
    from trc_monitor.comfort.resample import GridSettings
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.integers(-30, 60, 50 * pushes)) * 1_000_000 + 10 ** 12
    c = rng.normal(size=t.size)
    acc = SegmentAccumulator([Interval(segment_id='a', start_m=0.0, end_m=1.0)],
                             TraverseSettings(grid=GridSettings(fs_hz=100.0)))
    kept, last = [], None                      # one fix after another, as a loop
    for tk, ck in zip(t.tolist(), c.tolist()):
        if last is None or tk > last:
            kept.append((tk, ck))
            last = tk
    for part in np.array_split(np.arange(t.size), pushes):
        acc.push_position(t[part], c[part])
    assert acc.late_fixes == t.size - len(kept)
    got = list(zip(acc._fix_t.tolist(), acc._fix_c.tolist()))
    assert got == kept[len(kept) - len(got):]


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 400))
def test_window_speed_is_the_mean_min_max_of_the_fixes(seed, n):
    from trc_monitor.monitor.position import PositionSettings, PositionTracker
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.integers(1, 40, n)) * 1_000_000
    v = rng.uniform(0.0, 30.0, n)
    pos = PositionTracker(PositionSettings(history_s=1e6))
    pos.push_many(t, v, np.zeros(n))
    for _ in range(20):
        t0, t1 = np.sort(rng.integers(int(t[0]) - 10 ** 8, int(t[-1]) + 10 ** 8, 2))
        inside = v[(t >= t0) & (t <= t1)]
        got = pos.speed_over(int(t0), int(t1))
        if inside.size:
            assert got == (float(inside.mean()), float(inside.min()), float(inside.max()))
        elif (t <= t1).any():
            last = float(v[t <= t1][-1])
            assert got == (last, last, last)
        else:
            assert got is None


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), sizes=st.lists(st.integers(1, 700), min_size=1,
                                                     max_size=8))
def test_resampler_rows_equal_one_resampler_per_channel(seed, sizes):
    """push_rows of three channels: each row is what a resampler of that channel alone gives
    (the same numbers, counters and chunk boundaries), with jitter, reordering, duplicates,
    late samples, gaps and a restart."""
    from trc_monitor.comfort.resample import GridSettings, UniformResampler, row_chunk
    rng = np.random.default_rng(seed)
    n = sum(sizes)
    t = (np.arange(n) * 1e9 / 640 + rng.normal(0, 2e5, n)).astype(np.int64)
    t[n // 3:] += 120_000_000                          # a gap: filled samples
    t[n // 2:] += 11_000_000_000                       # a restart
    swap = rng.integers(0, n - 1, n // 20)
    t[swap], t[swap + 1] = t[swap + 1], t[swap].copy()  # reordered
    t[rng.integers(1, n, n // 50)] -= 200_000_000       # late
    dup = rng.integers(1, n, n // 50)
    t[dup] = t[dup - 1]                                 # repeated stamps
    x = rng.normal(size=(3, n)) + np.array([[9.8], [0.0], [0.1]])
    g = GridSettings(fs_hz=640.0)
    multi, single = UniformResampler(g), [UniformResampler(g) for _ in range(3)]
    got: list[list] = [[], [], []]
    want: list[list] = [[], [], []]
    a = 0
    for size in sizes + [0]:
        part = slice(a, a + size)
        a += size
        rows = multi.push_rows(t[part], x[:, part]) if size else multi.flush_rows()
        for j in range(3):
            got[j] += [row_chunk(c, j) for c in rows]
            want[j] += single[j].push(t[part], x[j, part]) if size else single[j].flush()
    for j in range(3):
        assert single[j].counters == multi.counters
        assert len(got[j]) == len(want[j])
        for c, w in zip(got[j], want[j]):
            assert (c.piece, c.origin_ns, c.k0) == (w.piece, w.origin_ns, w.k0)
            assert np.array_equal(c.values, w.values) and np.array_equal(c.gap, w.gap)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), sizes=st.lists(st.integers(1, 3000), min_size=1,
                                                     max_size=6))
def test_iso_of_weighted_samples_equals_iso_of_raw(seed, sizes):
    """The core feeds its ISO 2631-1 lateral stream the Wd samples of the EN 12299 stream:
    the same result as the stream filtering the raw samples itself."""
    from trc_monitor.comfort.en12299 import En12299Stream
    from trc_monitor.comfort.iso2631 import Iso2631Stream
    rng = np.random.default_rng(seed)
    x = rng.normal(0.0, 0.3, (3, sum(sizes))) + np.array([[0.0], [0.2], [9.8]])
    own, shared = Iso2631Stream(640.0, curve='Wd'), Iso2631Stream(640.0, curve='Wd')
    en, en_raw = En12299Stream(640.0), En12299Stream(640.0)
    a, t0 = 0, 10 ** 15
    blocks, blocks_raw = [], []
    for size in sizes:
        p = x[:, a:a + size]
        stamp = t0 + int(round(a * 1e9 / 640.0))
        blocks += en.push_grid(stamp, p[0].copy(), p[1].copy(), p[2].copy(),
                               np.zeros(size, bool))
        blocks_raw += en_raw.push(stamp, p[0], p[1], p[2])
        own.push(p[1])
        shared.push_weighted(en.weighted[1])
        a += size
    assert blocks == blocks_raw
    assert own.result() == shared.result()


def _loop_append(self, v, g):
    """RollingComfort._append before issue 18: one slice per window, stacked."""
    from trc_monitor.comfort.rolling import _series, _window_block
    s = self.settings
    n, h, m = s.window_n, s.hop_n, v.size
    if self._end + m > self._buf.size:
        keep = min(self._end, n)
        self._buf[:keep] = self._buf[self._end - keep:self._end]
        self._gap[:keep] = self._gap[self._end - keep:self._end]
        self._end = keep
    self._buf[self._end:self._end + m] = v
    self._gap[self._end:self._end + m] = g
    self._end += m
    first, last = self._count + 1, self._count + m
    self._count = last
    j0 = max(0, -(-(first - n) // h))
    ends = [n + j * h for j in range(j0, (last - n) // h + 1)] if last >= n else []
    if not ends:
        return []
    pos = [self._end - (last - e) for e in ends]
    win = np.stack([self._buf[p - n:p] for p in pos])
    gaps = np.array([self._gap[p - n:p].any() for p in pos])
    ms = _window_block(win, s)
    starts = np.array([e - n for e in ends], dtype=np.int64)
    return _series(ms, starts, gaps, self._origin, s).records()


def _loop_consume(self, chunks):
    """RollingComfort._consume before this change: each chunk in pieces of window_n samples,
    one ``_append`` (one transform and one ``mean_squares``) per piece."""
    from trc_monitor.comfort.resample import grid_time_ns
    from trc_monitor.comfort.rolling import _gap_result
    out = []
    for c in chunks:
        if c.piece != self._piece:
            if self._piece >= 0 and self._last_end_ns is not None:
                out.append(_gap_result(self._last_end_ns, c.origin_ns))
            self._piece, self._origin, self._count, self._end = c.piece, c.origin_ns, 0, 0
        n = self.settings.window_n
        for a in range(0, c.values.size, n):
            out.extend(self._append(c.values[a:a + n], c.gap[a:a + n]))
        self._last_end_ns = grid_time_ns(self._origin, self._count,
                                         self.settings.grid.period_ns)
    return out


def _loop_rolling(ws):
    from trc_monitor.comfort.rolling import RollingComfort

    class LoopRolling(RollingComfort):
        _consume = _loop_consume
        _append = _loop_append
    return LoopRolling(ws)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), sizes=st.lists(st.integers(1, 9000), min_size=1,
                                                     max_size=8),
       direction=st.sampled_from(['vertical', 'lateral']))
def test_stream_windows_equal_the_window_by_window_form(seed, sizes, direction):
    """One ring update per chunk, the windows' transforms batched and the element-wise steps
    over all rows: the records of the piece-by-piece form (pushes longer than the ring too)."""
    from trc_monitor.comfort.resample import GridSettings
    from trc_monitor.comfort.rolling import RollingComfort, WindowSettings

    rng = np.random.default_rng(seed)
    n = sum(sizes)
    t = (np.arange(n) * 1e9 / 640 + rng.normal(0, 1e5, n)).astype(np.int64)
    t[n // 2:] += rng.choice([0, 80_000_000, 12_000_000_000])   # a gap or a restart, sometimes
    x = rng.normal(0.0, 0.3, n) + 9.8
    ws = WindowSettings(grid=GridSettings(fs_hz=640.0), direction=direction)
    fast, slow = RollingComfort(ws), _loop_rolling(ws)
    got, want, a = [], [], 0
    for size in sizes:
        got += fast.push(t[a:a + size], x[a:a + size])
        want += slow.push(t[a:a + size], x[a:a + size])
        a += size
    assert got + fast.flush() == want + slow.flush()


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), sizes=st.lists(st.integers(1, 9000), min_size=1,
                                                     max_size=6))
def test_windows_of_two_streams_together_equal_each_alone(seed, sizes):
    """consume_together (the core's vertical and lateral windows in one transform) gives each
    stream the records of the piece-by-piece form fed alone."""
    from trc_monitor.comfort.resample import GridSettings, UniformResampler, row_chunk
    from trc_monitor.comfort.rolling import RollingComfort, WindowSettings, consume_together
    rng = np.random.default_rng(seed)
    n = sum(sizes)
    t = (np.arange(n) * 1e9 / 640 + rng.normal(0, 1e5, n)).astype(np.int64)
    t[2 * n // 3:] += rng.choice([0, 90_000_000])
    rows = rng.normal(0.0, 0.3, (2, n)) + np.array([[9.8], [0.1]])
    g = GridSettings(fs_hz=640.0)
    sets = [WindowSettings(grid=g, direction=d) for d in ('vertical', 'lateral')]
    fast = [RollingComfort(w) for w in sets]
    slow = [_loop_rolling(w) for w in sets]
    res = UniformResampler(g)
    got: list[list] = [[], []]
    want: list[list] = [[], []]
    a = 0
    for size in sizes + [0]:
        grid = res.push_rows(t[a:a + size], rows[:, a:a + size]) if size else res.flush_rows()
        a += size
        chunks = [[row_chunk(c, j) for c in grid] for j in (0, 1)]
        for j, out in enumerate(consume_together(fast, chunks)):
            got[j] += out
            want[j] += slow[j].consume_grid(chunks[j])
    assert got == want


def _plain_rows(plan, x, state):
    """The filter of one row by the form before this change (iir.filter_rows)."""
    from trc_monitor.comfort import iir
    return iir.filter_rows(plan, x, state)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), sizes=st.lists(st.integers(1, 9000), min_size=1,
                                                     max_size=5))
def test_filter_jobs_equal_each_filter_on_its_row(seed, sizes):
    """iir.filter_jobs (the blocks of every row in one zero-padded rFFT, every job's inverse
    in one irFFT, the BLAS products per job) against filter_rows of each plan on its row:
    the same outputs and states, exactly, for block and tail lengths of every kind."""
    from trc_monitor.comfort import iir
    from trc_monitor.comfort.filters import weighting_sos
    rng = np.random.default_rng(seed)
    plans = [iir.block_plan(weighting_sos(c, 640.0)) for c in ('Wd', 'Wd', 'Wb', 'Wk')]
    rows_of = (2, 1, 0, 0)
    states = [rng.normal(0.0, 0.1, (1, p.steady.size)) for p in plans]
    ref = [s.copy() for s in states]
    for size in sizes:
        x = rng.normal(0.0, 0.5, (3, size)) + np.array([[9.8], [0.2], [-0.1]])
        got = iir.filter_jobs(x, [(p, r, s) for p, r, s in zip(plans, rows_of, states)])
        for j, (p, r) in enumerate(zip(plans, rows_of)):
            y, ref[j] = _plain_rows(p, x[r:r + 1], ref[j])
            assert np.array_equal(got[j][0], y)
            assert np.array_equal(got[j][1], ref[j])
        states = [g[1] for g in got]


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), sizes=st.lists(st.integers(1, 6000), min_size=1,
                                                     max_size=6))
def test_filter_jobs_of_filters_equal_their_own_pushes(seed, sizes):
    """filters.push_jobs moves each filter on as its own push_rows does (the core's four
    EN 12299 / ISO 2631-1 filters, one zero row feeding both Wd filters as without a
    lateral axis)."""
    from trc_monitor.comfort.filters import WeightingFilter, push_jobs
    rng = np.random.default_rng(seed)
    curves = ('Wd', 'Wd', 'Wb', 'Wk')
    for rows_of in ((2, 1, 0, 0), (1, 1, 0, 0)):
        fast = [WeightingFilter(c, 640.0) for c in curves]
        slow = [WeightingFilter(c, 640.0) for c in curves]
        for size in sizes:
            x = rng.normal(0.0, 0.5, (3, size)) + np.array([[9.8], [0.0], [0.0]])
            if rows_of[0] == 1:
                x[1:] = 0.0
            got = push_jobs(list(zip(fast, rows_of)), x)
            for f, r, y in zip(slow, rows_of, got):
                assert np.array_equal(f.push_rows(x[r:r + 1]), y)


def test_zero_padded_blocks_transform_as_rfft_pads_them():
    """The claim filter_jobs rests on: numpy's rFFT of blocks zero-padded by hand (several
    rows, its vectorised path) equals rfft(block, 2 L) of each block alone; and the inverse
    of several rows equals each row's inverse."""
    rng = np.random.default_rng(0)
    for k, nb in ((1, 1), (1, 10), (3, 10), (4, 16), (2, 7)):
        x = rng.normal(size=(k, nb, 512))
        pad = np.zeros((k, nb, 1024))
        pad[..., :512] = x
        spec = np.fft.rfft(pad, axis=-1)
        back = np.fft.irfft(spec, 1024, axis=-1)
        for i in range(k):
            for b in range(nb):
                assert np.array_equal(spec[i, b], np.fft.rfft(x[i, b], 1024))
                assert np.array_equal(back[i, b], np.fft.irfft(spec[i, b], 1024))


def test_windows_transformed_together_as_each_alone():
    """The claim consume_together rests on: the rFFT of a batch of windows (1 to 40 rows,
    3200 and 2560 samples) is, row by row, the rFFT of each window alone."""
    rng = np.random.default_rng(1)
    for n in (3200, 2560):
        w = rng.normal(size=(40, n)) + 9.8
        for k in (1, 2, 3, 4, 5, 8, 16, 17, 40):
            spec = np.fft.rfft(w[:k], axis=-1)
            for i in range(k):
                assert np.array_equal(spec[i], np.fft.rfft(w[i]))


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(0, 300), k=st.integers(1, 12))
def test_position_windows_equal_one_look_up_per_window(seed, n, k):
    from trc_monitor.monitor.position import PositionSettings, PositionTracker
    rng = np.random.default_rng(seed)
    pos = PositionTracker(PositionSettings(direction=int(rng.choice([1, -1])), history_s=1e6))
    t = np.cumsum(rng.integers(1, 40, n)) * 1_000_000 + 10 ** 12
    if n:
        pos.push_many(t, rng.uniform(0.0, 30.0, n), rng.uniform(-50.0, 900.0, n))
    lo = int(t[0]) - 10 ** 9 if n else 10 ** 12
    hi = int(t[-1]) + 10 ** 9 if n else 10 ** 12 + 10 ** 9
    t0 = rng.integers(lo, hi, k).tolist()
    t1 = [a + int(d) for a, d in zip(t0, rng.integers(1, 6 * 10 ** 9, k))]
    chains, speeds = pos.windows(t0, t1)
    assert chains == [pos.chainage_at(b) for b in t1]
    assert speeds == [pos.speed_over(a, b) for a, b in zip(t0, t1)]


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), k=st.integers(1, 12), shuffle=st.booleans())
def test_raw_windows_equal_one_window_at_a_time(seed, k, shuffle):
    rng = np.random.default_rng(seed)
    raw = RawStats(keep_s=8.0)
    t = np.cumsum(rng.integers(1, 40_000_000, 600)) + 10 ** 18
    if shuffle:
        t = t[np.argsort(t + rng.integers(0, 10 ** 9, t.size), kind='stable')]
    x = rng.normal(0.0, 0.2, t.size) * rng.choice([1.0, 1e-3, -1.0], t.size)
    bad = rng.random(t.size) < 0.05
    for part in np.array_split(np.arange(t.size), 4):
        raw.add(t[part][~bad[part]], x[part][~bad[part]], t[part][bad[part]])
    end = int(t.max())
    t0 = rng.integers(end - 12 * 10 ** 9, end + 10 ** 9, k).tolist()
    t1 = [a + int(d) for a, d in zip(t0, rng.integers(1, 6 * 10 ** 9, k))]
    got = raw.windows(t0, t1)
    want = [raw.window(a, b) for a, b in zip(t0, t1)]
    assert len(got) == len(want)
    for g, w in zip(got, want):
        assert g[0] == w[0] and g[3] == w[3]
        if w[0]:
            assert g == w
        else:
            assert math.isnan(g[1]) and math.isnan(g[2])


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), m=st.integers(1, 8))
def test_interval_index_by_edges_equals_the_search_by_starts(seed, m):
    from trc_monitor.base.interval import Interval
    from trc_monitor.comfort.distance import _Intervals
    rng = np.random.default_rng(seed)
    cuts = np.sort(rng.choice(np.arange(0, 2000, 5), 2 * m, replace=False)).astype(float)
    if rng.random() < 0.5:                          # adjacent segments
        cuts[2:-1:2] = cuts[1:-2:2]
    ivs = [Interval(segment_id=f's{i}', start_m=float(cuts[2 * i]),
                    end_m=float(cuts[2 * i + 1])) for i in range(m)]
    iv = _Intervals([ivs[i] for i in rng.permutation(m)])
    c = np.concatenate([cuts, cuts - 1e-9, cuts + 1e-9, rng.uniform(-100, 2100, 200)])
    assert np.array_equal(iv.index(c), iv.index_by_starts(c))


def test_fast_records_equal_the_dataclass_constructor():
    from trc_monitor.comfort.frozen import maker
    from trc_monitor.comfort.rolling import WindowResult
    from trc_monitor.monitor.core import IndexRecord
    w = dict(t_start_ns=1, t_end_ns=2, valid=True, reason='', wz=2.5, a_w_rms_mps2=0.1,
             cc_mps2=0.2, iso_aw_mps2=0.3)
    a, b = maker(WindowResult)(**w), WindowResult(**w)
    assert a == b and repr(a) == repr(b) and vars(a) == vars(b) and hash(a) == hash(b)
    r = dict(t_start_ns=1, t_end_ns=2, vertical=b, lateral=None, speed_mps=None,
             chainage_m=None, segment_id='', prediction=None)
    a2, b2 = maker(IndexRecord)(**r), IndexRecord(**r)
    assert a2 == b2 and repr(a2) == repr(b2) and vars(a2) == vars(b2)
    import dataclasses
    import pickle
    for x, y in ((a, b), (a2, b2)):
        assert pickle.loads(pickle.dumps(x)) == y and pickle.dumps(x) == pickle.dumps(y)
        assert dataclasses.replace(x) == y
    with pytest.raises(AttributeError):
        a.wz = 1.0                                   # still frozen
    from trc_monitor.monitor.config import MonitorSettings
    with pytest.raises(TypeError):
        maker(MonitorSettings)                       # has __post_init__


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 50))
def test_grid_count_of_one_offset_equals_the_array_form(seed, n):
    from trc_monitor.comfort.resample import _grid_count, _grid_counts
    rng = np.random.default_rng(seed)
    p = float(rng.choice([1e9 / 640, 1e9 / 100, 1e9 / 3, 1e9 / 512]))
    off = np.concatenate([rng.uniform(0, 1e10, n), np.arange(n) * p,
                          np.nextafter(np.arange(n) * p, 0.0)])
    want = _grid_counts(off, p)
    assert [_grid_count(float(o), p) for o in off] == want.tolist()


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 60), newest=st.booleans())
def test_in_order_pushes_have_no_late_sample(seed, n, newest):
    """UniformResampler.push_rows skips its late search for a push in order whose first stamp
    is not late: the search of the form before then finds nothing late."""
    rng = np.random.default_rng(seed)
    t = np.sort(rng.integers(0, 10 ** 9, n)).astype(np.int64)
    reorder = 50_000_000
    prev = int(rng.integers(-10 ** 9, 2 * 10 ** 9)) if newest else None
    if prev is not None and t[0] < prev - reorder:
        return                                       # not the fast path's case
    head = np.array([t[0] if prev is None else prev], np.int64)
    seen = np.maximum.accumulate(np.concatenate((head, t[:-1])))
    assert not (t < seen - reorder).any()


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), sizes=st.lists(st.integers(1, 60), min_size=1,
                                                     max_size=6), regular=st.booleans())
def test_stamp_guard_batches_equal_one_sample_at_a_time(seed, sizes, regular):
    """StampGuard.push of batches (the in-order batch taken whole) accepts what the guard fed
    one sample at a time accepts."""
    from trc_monitor.monitor.stamps import imu_guard
    rng = np.random.default_rng(seed)
    n = sum(sizes)
    t = np.cumsum(rng.integers(1_000_000, 2_000_000, n)).astype(np.int64) + 10 ** 12
    if not regular:
        t[rng.integers(0, n, 3)] += rng.choice([-1, 1], 3) * 10 ** 11
        t[rng.integers(0, n, 3)] -= 80_000_000
    x = rng.normal(size=(n, 3))
    fast, slow = imu_guard(640.0, 0.05), imu_guard(640.0, 0.05)
    got, want, a = [], [], 0
    for size in sizes:
        got += [(r[0].tolist(), r[1].tolist(), r[2]) for r in fast.push(t[a:a + size],
                                                                          x[a:a + size])]
        for i in range(a, a + size):
            want += [(r[0].tolist(), r[1].tolist(), r[2]) for r in slow.push(t[i:i + 1],
                                                                              x[i:i + 1])]
        a += size

    def flat(runs):
        return [(s, row, b) for ts, xs, b in runs for s, row in zip(ts, xs)]
    assert flat(got) == flat(want)
    assert (fast.outliers, fast.jumps_forward, fast.jumps_back) == (
        slow.outliers, slow.jumps_forward, slow.jumps_back)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), sizes=st.lists(st.integers(1, 80), min_size=1,
                                                     max_size=6), source=st.sampled_from(
                                                         ['pose_x', 'speed']))
def test_position_pushes_equal_the_sample_loop(seed, sizes, source):
    """PositionTracker.push_many (with its path for batches kept whole) keeps a sample when
    its values are finite and its stamp is later than every stamp kept before it."""
    from trc_monitor.monitor.position import PositionSettings, PositionTracker
    rng = np.random.default_rng(seed)
    n = sum(sizes)
    t = np.cumsum(rng.integers(1, 40, n)) * 1_000_000
    v, x = rng.uniform(0, 30, n), rng.uniform(0, 1000, n)
    if rng.random() < 0.5:
        v[rng.integers(0, n, 2)] = np.nan
        sw = rng.integers(0, n - 1, 2) if n > 1 else []
        for i in sw:
            t[i], t[i + 1] = t[i + 1], t[i]
    pos = PositionTracker(PositionSettings(source=source, history_s=1e6))
    a = 0
    for size in sizes:
        pos.push_many(t[a:a + size], v[a:a + size], x[a:a + size])
        a += size
    kept, last = [], None
    for i in range(n):
        if np.isfinite(v[i]) and np.isfinite(x[i]) and (last is None or t[i] > last):
            kept.append(i)
            last = t[i]
    assert pos._t.tolist() == t[kept].tolist()
    assert pos.rejected == n - len(kept)
    assert pos._v.tolist() == np.abs(v[kept]).tolist()
    if source == 'pose_x':
        assert pos._c.tolist() == x[kept].tolist()


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), sizes=st.lists(st.integers(1, 3000), min_size=1,
                                                     max_size=6))
def test_filters_sharing_transforms_equal_each_filter_alone(seed, sizes):
    from trc_monitor.comfort.filters import WeightingFilter, push_shared
    x = np.random.default_rng(seed).normal(0.0, 0.3, sum(sizes)) + 9.8
    shared = [WeightingFilter('Wb', 640.0), WeightingFilter('Wk', 640.0)]
    alone = [WeightingFilter('Wb', 640.0), WeightingFilter('Wk', 640.0)]
    a = 0
    for size in sizes:
        rows = x[None, a:a + size]
        got = push_shared(shared, rows)
        for f, y in zip(alone, got):
            assert np.array_equal(f.push_rows(rows), y)
        a += size


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(0, 300))
def test_imu_samples_dropped_are_counted_as_by_the_row_masks(seed, n):
    """MonitorCore.push_imu's non-finite and out-of-range counts, against the masks of
    the form before issue 18 (isfinite rows, then |a| <= limit on the finite ones)."""
    from test_monitor_core import make_core
    rng = np.random.default_rng(seed)
    a = rng.normal(0.0, 1.0, (n, 3)) + [0.0, 0.0, 9.8]
    kinds = rng.random((n, 3))
    a[kinds < 0.03] = np.nan
    a[(kinds > 0.97) & (kinds < 0.98)] = np.inf
    a[kinds > 0.98] = 1e4
    if rng.random() < 0.3:
        a = np.nan_to_num(np.clip(a, -50, 50))            # all good, sometimes
    t = 10 ** 15 + (np.arange(n) * 1e9 / 640).astype(np.int64)
    core = make_core()
    core.push_imu(t, a)
    finite = np.isfinite(a).all(axis=1)
    ok = finite & (np.abs(np.where(np.isfinite(a), a, 0.0))
                   <= core.settings.accel_limit_mps2).all(axis=1)
    c = core.counters()
    assert c['nonfinite_samples'] == int(np.count_nonzero(~finite))
    assert c['out_of_range_samples'] == int(np.count_nonzero(finite & ~ok))
    assert c['imu_samples'] == int(np.count_nonzero(ok))


@pytest.mark.parametrize('vertical, lateral', [('+z', '+y'), ('-x', '+z'), ('+y', '-x'),
                                               ('-z', 'none'), ('+x', '')])
def test_axis_rows_equal_apply_and_longitudinal(vertical, lateral):
    from trc_monitor.monitor.axes import AxisMap
    a = np.random.default_rng(3).normal(0.0, 3.0, (500, 3))
    m = AxisMap(vertical=vertical, lateral=lateral)
    v, lat = m.apply(a)
    want = [v] if lat is None else [v, lat, m.longitudinal(a)]
    got = m.rows(a)
    assert got.shape == (len(want), 500)
    for g, w in zip(got, want):
        assert np.array_equal(g, w)


def _loop_place(self, tk, v, g, piece, ch, idx, unknown=None):
    """SegmentAccumulator._place before this change: numpy scalars read run by run."""
    from trc_monitor.comfort.distance import UNKNOWN, _Run
    out = []
    self.no_position += int(np.count_nonzero(idx == UNKNOWN))
    cuts = np.flatnonzero(np.diff(idx)) + 1
    for a, b in zip([0] + cuts.tolist(), cuts.tolist() + [idx.size]):
        k = int(idx[a])
        run = self._run
        if run is not None and (run.piece != piece or run.idx != k):
            same_piece = run.piece == piece
            out.append(self._close(exited=same_piece and k != UNKNOWN))
            run = None
        prev = self._prev
        if prev is not None and prev[0] != piece:      # the segments crossed in a silence
            out.extend(self._crossed(self._prev_t_ns, prev[1], self._prev_c, int(tk[a]), k,
                                     float(ch[a])))
        if k >= 0 and run is None:
            entered = prev is not None and prev[0] == piece and prev[1] != UNKNOWN
            run = self._run = _Run(idx=k, piece=piece, entered=entered,
                                   t_start_ns=int(round(tk[a])), entry_m=float(ch[a]))
        if run is not None:
            take = min(b - a, self._max_n - run.n)
            if take < b - a:
                run.overflow = True
            if take > 0:
                run.parts.append(v[a:a + take])
                run.gap = run.gap or bool(g[a:a + take].any())
            run.n += take
            run.t_last_ns = int(round(tk[b - 1]))
            run.exit_m = float(ch[b - 1])
        self._prev = (piece, k)
        self._prev_t_ns, self._prev_c = int(tk[b - 1]), float(ch[b - 1])
    return out


def _drain_before(self, *, final):
    """SegmentAccumulator._drain before the one-interval look-up: every chunk's samples looked
    up one by one (``index``) and placed with their indices."""
    from trc_monitor.comfort.distance import UNKNOWN
    out = []
    if not self._fix_t.size:
        if final:
            self.no_position += sum(p[0].size for p in self._pending)
            self._pending.clear()
            self._pending_n = 0
        return out
    base = int(self._fix_t[0])
    first = base if self._first_fix_ns is None else self._first_fix_ns
    t_first = float(first - base)
    last = float(self._fix_t[-1] - base)
    ft = (self._fix_t - base).astype(np.float64)
    while self._pending:
        tk, v, g, piece = self._pending[0]
        rel = tk - base
        if rel[-1] > last and not final:
            n = int(rel.searchsorted(last, side='right'))
            if n == 0:
                break
            self._pending[0] = (tk[n:], v[n:], g[n:], piece)
            tk, v, g, rel = tk[:n], v[:n], g[:n], rel[:n]
        else:
            self._pending.popleft()
        self._pending_n -= tk.size                  # (the queue's count, kept as the class does)
        ch = np.interp(rel, ft, self._fix_c)
        idx = self._iv.index(ch)
        unknown = 0
        if rel[0] < t_first or rel[-1] > last:
            far = (rel < t_first) | (rel > last)
            idx[far] = UNKNOWN
            unknown = int(np.count_nonzero(far))
        out.extend(self._place(tk, v, g, piece, ch, idx, unknown))
        self._placed_until = float(tk[-1])
    if self._placed_until is not None and self._fix_t.size > 2:
        j = int(np.searchsorted(self._fix_t, self._placed_until, side='right')) - 1
        if j > 0:
            self._keep_fixes_from(j)      # the same trim, on the buffers kept now
    return out


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), sizes=st.lists(st.integers(1, 4000), min_size=1,
                                                     max_size=6))
def test_traverse_placement_equals_the_run_by_run_form(seed, sizes):
    """SegmentAccumulator._place (the runs' bounds read in one step) and _drain (a chunk
    within one interval placed as one run without the per-sample look-up) against the forms
    before, on a train going back and forth over adjacent and separate segments, standing
    still inside one, with a gap, a restart and the length limit."""
    from trc_monitor.base.interval import Interval
    from trc_monitor.comfort.distance import SegmentAccumulator, TraverseSettings
    from trc_monitor.comfort.resample import GridSettings, UniformResampler

    class LoopAcc(SegmentAccumulator):
        _place = _loop_place
        _drain = _drain_before

    rng = np.random.default_rng(seed)
    ivs = [Interval(segment_id='a', start_m=0.0, end_m=40.0),
           Interval(segment_id='b', start_m=40.0, end_m=90.0),
           Interval(segment_id='c', start_m=120.0, end_m=200.0)]
    ts = TraverseSettings(grid=GridSettings(fs_hz=640.0), max_traverse_s=float(
        rng.choice([3.0, 600.0])))
    n = sum(sizes)
    t = (np.arange(n) * 1e9 / 640).astype(np.int64) + 10 ** 12
    t[n // 2:] += rng.choice([0, 90_000_000, 11_000_000_000])
    x = rng.normal(0.0, 0.3, n)
    fix_t = np.arange(int(t[0]) - 10 ** 9, int(t[-1]) + 2 * 10 ** 9, 20_000_000)
    fix_c = 100.0 + 110.0 * np.sin(np.arange(fix_t.size) * rng.uniform(0.002, 0.02))
    if rng.random() < 0.3:                    # standing still: every chunk in one interval
        fix_c[:] = float(rng.choice([20.0, 40.0, 100.0, 150.0]))
    accs = [SegmentAccumulator(ivs, ts), LoopAcc(ivs, ts)]
    outs: list[list] = [[], []]
    for acc, out in zip(accs, outs):
        res = UniformResampler(ts.grid)
        a, j = 0, 0
        for size in sizes:
            out += acc.consume_grid(res.push(t[a:a + size], x[a:a + size]))
            k = int(np.searchsorted(fix_t, t[min(a + size, n - 1)]))
            out += acc.push_position(fix_t[j:k], fix_c[j:k])
            a, j = a + size, k
        out += acc.consume_grid(res.flush())
        out += acc.push_position(fix_t[j:], fix_c[j:])
        out += acc.finish()
    assert outs[0] == outs[1]
    assert accs[0].no_position == accs[1].no_position


def test_a_long_push_keeps_the_ring_bounded_and_the_records():
    """A push of 10 minutes at once (beyond consume_together's part length) gives the records
    of the piece-by-piece form, and the ring and the window copies stay bounded."""
    from trc_monitor.comfort.resample import GridSettings
    from trc_monitor.comfort.rolling import RollingComfort, WindowSettings
    rng = np.random.default_rng(7)
    n = 640 * 600
    t = (np.arange(n) * 1e9 / 640 + rng.normal(0, 1e5, n)).astype(np.int64)
    x = rng.normal(0.0, 0.3, n) + 9.8
    ws = WindowSettings(grid=GridSettings(fs_hz=640.0))
    fast, slow = RollingComfort(ws), _loop_rolling(ws)
    got = fast.push(t, x) + fast.flush()
    assert got == slow.push(t, x) + slow.flush()
    assert len(got) == 596
    assert fast._buf.size <= 2 * 64 * ws.hop_n + ws.window_n


def test_a_long_push_of_many_pieces_keeps_the_window_copies_bounded(monkeypatch):
    """10 minutes at once with an 11 s silence after every 50 s (a new piece each time, each
    shorter than a part): the records of the piece-by-piece form, and the copies of the
    windows taken at once stay those of one part, not of the whole push."""
    import trc_monitor.comfort.rolling as rolling
    from trc_monitor.comfort.resample import GridSettings
    from trc_monitor.comfort.rolling import RollingComfort, WindowSettings
    rows = []
    real = rolling._Rows.__init__

    def counted(self, capacity, n):
        rows.append(capacity)
        real(self, capacity, n)
    monkeypatch.setattr(rolling._Rows, '__init__', counted)
    rng = np.random.default_rng(8)
    n = 640 * 600
    t = (np.arange(n) * 1e9 / 640).astype(np.int64) + (np.arange(n) // (640 * 50)) * 11 * 10**9
    x = rng.normal(0.0, 0.3, n) + 9.8
    ws = WindowSettings(grid=GridSettings(fs_hz=640.0))
    fast, slow = RollingComfort(ws), _loop_rolling(ws)
    got = fast.push(t, x) + fast.flush()
    assert got == slow.push(t, x) + slow.flush()
    assert len(got) > 400 and rows
    part = ws.window_n * max(1, 64 * ws.hop_n // ws.window_n)   # consume_together's part
    # a part's windows: one per hop, two more for each piece it holds
    assert max(rows) <= part // ws.hop_n + 2 * (-(-part // ws.window_n))


def test_a_fast_record_needs_every_field_in_order():
    from trc_monitor.comfort.frozen import maker
    from trc_monitor.comfort.rolling import WindowResult
    w = dict(t_start_ns=1, t_end_ns=2, valid=True, reason='', wz=2.5, a_w_rms_mps2=0.1,
             cc_mps2=0.2, iso_aw_mps2=0.3)
    make = maker(WindowResult)
    with pytest.raises(TypeError, match='WindowResult: fields'):
        make(t_start_ns=1)
    with pytest.raises(TypeError):
        make(**w, bogus=1)
    with pytest.raises(TypeError):
        make(**dict(reversed(list(w.items()))))


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 400), spread=st.sampled_from(
    [0.0, 1e-9, 0.5, 30.0, 500.0]))
def test_one_interval_look_up_equals_the_look_up_of_every_sample(seed, n, spread):
    """_Intervals.index_one gives the index every sample shares when it answers, and answers
    unless the samples lie between different edges or one is NaN (chunks near edges, across
    edges, on edges, off the line in one gap or in several)."""
    from trc_monitor.base.interval import Interval
    from trc_monitor.comfort.distance import _Intervals
    rng = np.random.default_rng(seed)
    iv = _Intervals([Interval(segment_id='a', start_m=0.0, end_m=40.0),
                     Interval(segment_id='b', start_m=40.0, end_m=90.0),
                     Interval(segment_id='c', start_m=120.0, end_m=200.0)])
    centre = float(rng.choice([-5.0, 0.0, 20.0, 40.0, 89.999, 90.0, 105.0, 120.0, 200.0,
                               250.0]))
    c = centre + rng.uniform(-spread, spread, n)
    if rng.random() < 0.1:
        c[rng.integers(0, n)] = np.nan
    full = iv.index(c)
    one = iv.index_one(c)
    if one is None:
        between = np.searchsorted(iv._edges, c, side='right')
        assert np.isnan(c).any() or np.unique(between).size > 1
    else:
        assert not np.isnan(c).any()
        assert full.tolist() == [one] * n
    assert iv.index_one(np.empty(0)) is None


def _grid_kernel_before(off_ns, x, k_start, period_ns, max_gap_ns):
    """resample._grid_kernel before the one-sample-per-interval case: the brackets gathered."""
    from trc_monitor.comfort.resample import _BLOCK, _grid_count, _grid_counts
    lead = x.shape[:-1]
    if off_ns.size < 2:
        return np.empty((*lead, 0)), np.empty(0, dtype=bool)
    n = off_ns.size
    k_end = _grid_count(float(off_ns[-1]), period_ns)
    if k_end <= k_start:
        return np.empty((*lead, 0)), np.empty(0, dtype=bool)
    vals = np.empty((*lead, k_end - k_start))
    gap = np.empty(k_end - k_start, dtype=bool)
    for a in range(1, n, _BLOCK):
        b = min(a + _BLOCK, n)
        o, v = off_ns[a - 1:b], x[..., a - 1:b]
        c = np.maximum(_grid_counts(o, period_ns), k_start)
        if a == 1:
            c[0] = k_start
        i = np.repeat(np.arange(1, o.size), c[1:] - c[:-1])
        g = np.arange(c[0], c[-1], dtype=np.float64) * period_ns
        im1 = i - 1
        o0, x0 = o.take(im1), v.take(im1, axis=-1)
        span = o.take(i) - o0
        vals[..., c[0] - k_start:c[-1] - k_start] = x0 + (v.take(i, axis=-1) - x0) * (
            (g - o0) / span)
        gap[c[0] - k_start:c[-1] - k_start] = span > max_gap_ns
    return vals, gap


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 3000), kind=st.sampled_from(
    ['regular', 'phase', 'jitter', 'slow', 'fast', 'one_off']), rows=st.integers(1, 3))
def test_grid_kernel_equals_the_gathered_form(seed, n, kind, rows):
    """_grid_kernel (an interval per grid sample read as the arrays' ends) against the form
    before: stamps at the grid rate in phase and out of it, jittered, slower and faster than
    the grid, one interval holding two samples; continued from a later k_start too."""
    from trc_monitor.comfort.resample import _grid_kernel
    rng = np.random.default_rng(seed)
    p = 1e9 / 640
    k = np.arange(n, dtype=np.float64)
    off = {'regular': k * p, 'phase': k * p + 0.3 * p, 'jitter': k * p + rng.uniform(
        0, 0.4 * p, n), 'slow': k * p * 1.7, 'fast': k * p * 0.6, 'one_off': k * p}[kind]
    if kind == 'one_off' and n > 3:
        off[n // 2:] += p                      # a hole of one grid period
    off = np.unique(off)
    x = rng.normal(0.0, 1.0, (rows, off.size)) + 9.8
    for k_start in (0, int(rng.integers(0, max(1, off.size // 2) + 1))):
        if k_start and off[0] > k_start * p:
            continue
        got = _grid_kernel(off, x, k_start, p, 1.5 * p)
        want = _grid_kernel_before(off, x, k_start, p, 1.5 * p)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])


class _DebouncedBefore:
    """alerts._Debounced before the steady-level shortcut: both scans on every update."""

    def __init__(self, n_up, n_down):
        self.level = 0
        self._up = deque(maxlen=n_up)
        self._down = deque(maxlen=n_down)

    def update(self, raw, hold):
        self._up.append(raw)
        self._down.append(hold)
        if len(self._up) == self._up.maxlen and min(self._up) > self.level:
            self.level = min(self._up)
            return self.level
        if len(self._down) == self._down.maxlen and max(self._down) < self.level:
            self.level = max(self._down)
            return self.level
        return None


@settings(max_examples=80, deadline=None)
@given(n_up=st.integers(1, 7), n_down=st.integers(1, 7), levels=st.lists(
    st.tuples(st.integers(0, 2), st.integers(-1, 1)), min_size=1, max_size=200))
def test_debounced_level_equals_the_scan_on_every_update(n_up, n_down, levels):
    """_Debounced.update (no scan unless the newest sample could move the level) against the
    form that scans both deques on every update: the same changes, the same levels."""
    from trc_monitor.base.enums import AlertLevel
    from trc_monitor.monitor.alerts import _Debounced
    fast, slow = _Debounced(n_up, n_down), _DebouncedBefore(n_up, n_down)
    for raw, drop in levels:
        hold = AlertLevel(max(0, min(raw, raw + drop)))
        raw = AlertLevel(raw)
        assert fast.update(raw, hold) == slow.update(raw, hold)
        assert fast.level == slow.level
