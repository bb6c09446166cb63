"""The monitor core's faster paths (issue 18) against the forms they replaced.

Each reference below is the previous implementation (loop per bucket, per window or per axis),
kept here: the fast code must give the same numbers, exactly unless a bound is stated.
"""
import math
from collections import deque

import numpy as np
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
