"""Running raw statistics of the mapped vertical acceleration, for the sensor-fault rules.

Samples are summed in buckets of ``bucket_s`` by stamp, so a window's mean and standard deviation
cost one pass over a few dozen buckets, whatever the sample rate. Memory is bounded by
``keep_s``. The buckets are columns of one array (keys sorted), so adding a push and reading a
window are a few array operations, not a Python loop per bucket.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

_N, _SUM, _SQ, _BAD = range(4)
_add = np.add.reduce


class RawStats:
    """Running statistics of the raw vertical signal, for the sensor-fault rule.

    Mean, standard deviation and non-finite count in ``bucket_s`` buckets kept for ``keep_s``.
    """

    def __init__(self, *, bucket_s: float = 0.1, keep_s: float = 30.0) -> None:
        self._b = int(bucket_s * 1e9)
        self._keep = int(keep_s / bucket_s)
        self._keys = np.empty(0, np.int64)       # bucket index, increasing
        self._cols = np.zeros((4, 0))            # n, sum, sum of squares, nonfinite

    def add(self, t_ns: NDArray[np.int64], x: NDArray[np.float64], nonfinite_t_ns:
            NDArray[np.int64]) -> None:
        """Count samples ``x`` at ``t_ns`` and the stamps of non-finite samples."""
        for ts, vals in ((t_ns, x), (nonfinite_t_ns, None)):
            if ts.size == 0:
                continue
            keys, inv = _keys(ts // self._b)
            at = self._columns(keys)
            count = np.bincount(inv, minlength=keys.size)
            if vals is None:
                self._cols[_BAD, at] += count
                continue
            self._cols[_N, at] += count
            self._cols[_SUM, at] += np.bincount(inv, weights=vals, minlength=keys.size)
            self._cols[_SQ, at] += np.bincount(inv, weights=vals * vals, minlength=keys.size)
        if self._keys.size > self._keep:
            self._keys = self._keys[-self._keep:]
            self._cols = self._cols[:, -self._keep:]

    def _columns(self, keys: NDArray[np.int64]) -> NDArray[np.intp]:
        """The columns of ``keys`` (sorted, unique), made (zero) where they are new."""
        old = self._keys.size
        if not old or keys[0] > self._keys[-1]:       # the usual case: all after the last
            self._keys = np.concatenate((self._keys, keys))
            self._cols = np.concatenate((self._cols, np.zeros((4, keys.size))), axis=1)
            return np.arange(old, old + keys.size)
        at = np.searchsorted(self._keys, keys)
        known = at < self._keys.size
        known[known] = self._keys[at[known]] == keys[known]
        if not known.all():
            merged = np.union1d(self._keys, keys)
            cols = np.zeros((4, merged.size))
            cols[:, np.searchsorted(merged, self._keys)] = self._cols
            self._keys, self._cols = merged, cols
            at = np.searchsorted(merged, keys)
        return at

    def window(self, t0_ns: int, t1_ns: int) -> tuple[int, float, float, int]:
        """(n, mean, std, nonfinite) of the buckets inside [t0, t1)."""
        k0, k1 = t0_ns // self._b, (t1_ns - 1) // self._b
        a = int(self._keys.searchsorted(k0, side='left'))
        b = int(self._keys.searchsorted(k1, side='right'))
        if b <= a:
            return 0, math.nan, math.nan, 0
        part = self._cols[:, a:b]
        n, bad = float(_add(part[_N])), int(_add(part[_BAD]))      # whole numbers: exact
        if n == 0:
            return 0, math.nan, math.nan, bad
        # summed newest first, one bucket after another (the order of the loop this replaced)
        s = float(part[_SUM, ::-1].cumsum()[-1]) + 0.0
        ss = float(part[_SQ, ::-1].cumsum()[-1]) + 0.0
        mean = s / n
        return int(n), mean, math.sqrt(max(ss / n - mean * mean, 0.0)), bad


def _keys(k: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.intp]]:
    """``np.unique(k, return_inverse=True)``, without the sort when ``k`` is non-decreasing."""
    if k.size > 1 and bool((k[1:] >= k[:-1]).all()):
        new = np.empty(k.size, dtype=bool)
        new[0] = True
        np.not_equal(k[1:], k[:-1], out=new[1:])
        return k[new], np.cumsum(new, dtype=np.intp) - 1
    keys, inv = np.unique(k, return_inverse=True)
    return keys, inv.reshape(-1)
