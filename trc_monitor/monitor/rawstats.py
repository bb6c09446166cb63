"""Running raw statistics of the mapped vertical acceleration, for the sensor-fault rules.

Samples are summed in buckets of ``bucket_s`` by stamp, so a window's mean and standard deviation
cost one pass over a few dozen buckets, whatever the sample rate. Memory is bounded by
``keep_s``.
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np
from numpy.typing import NDArray


class RawStats:
    """Running statistics of the raw vertical signal, for the sensor-fault rule.

    Mean, standard deviation and non-finite count in ``bucket_s`` buckets kept for ``keep_s``.
    """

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
