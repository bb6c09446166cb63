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


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), sizes=st.lists(st.integers(1, 4000), min_size=1,
                                                     max_size=8),
       direction=st.sampled_from(['vertical', 'lateral']))
def test_stream_windows_equal_the_window_by_window_form(seed, sizes, direction):
    from trc_monitor.comfort.resample import GridSettings
    from trc_monitor.comfort.rolling import RollingComfort, WindowSettings

    class LoopRolling(RollingComfort):
        _append = _loop_append

    rng = np.random.default_rng(seed)
    n = sum(sizes)
    t = (np.arange(n) * 1e9 / 640 + rng.normal(0, 1e5, n)).astype(np.int64)
    t[n // 2:] += rng.choice([0, 80_000_000])           # a gap, sometimes
    x = rng.normal(0.0, 0.3, n) + 9.8
    ws = WindowSettings(grid=GridSettings(fs_hz=640.0), direction=direction)
    fast, slow = RollingComfort(ws), LoopRolling(ws)
    got, want, a = [], [], 0
    for size in sizes:
        got += fast.push(t[a:a + size], x[a:a + size])
        want += slow.push(t[a:a + size], x[a:a + size])
        a += size
    assert got + fast.flush() == want + slow.flush()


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
