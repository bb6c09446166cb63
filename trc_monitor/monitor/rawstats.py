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
            if vals is not None and (not self._keys.size or keys[0] > self._keys[-1]):
                # the usual case, every bucket new: its columns are the sums themselves (the
                # same numbers as zeros plus the sums: a bincount sum is never -0.0)
                nk = keys.size
                new = np.empty((4, nk))
                new[_N] = np.bincount(inv, minlength=nk)
                new[_SUM] = np.bincount(inv, weights=vals, minlength=nk)
                new[_SQ] = np.bincount(inv, weights=vals * vals, minlength=nk)
                new[_BAD] = 0.0
                self._keys = np.concatenate((self._keys, keys))
                self._cols = np.concatenate((self._cols, new), axis=1)
                continue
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
            # the union of two sorted unique arrays (as np.union1d, whose np.unique would
            # import numpy.ma, 20 ms of a replay's start)
            merged = np.sort(np.concatenate((self._keys, keys[~known])))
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


    def windows(self, t0_ns: list[int], t1_ns: list[int]) -> list[tuple[int, float, float, int]]:
        """``[window(t0, t1) ...]`` of several windows in a few array operations.

        The counts are whole numbers (exact in any order); each window's sums are taken newest
        bucket first, one bucket after another, as :meth:`window` does: the buckets of every
        window are gathered newest first into the rows of one array, padded after the oldest
        with zeros (adding +0.0 leaves a sum as it is, up to the sign of a zero, which the
        ``+ 0.0`` of :meth:`window` removes alike), and summed along the rows by a cumulative
        sum, which adds one element after another.
        """
        b_ns = self._b
        k0 = np.array(t0_ns, np.int64) // b_ns
        k1 = (np.array(t1_ns, np.int64) - 1) // b_ns
        a = self._keys.searchsorted(k0, side='left')
        b = self._keys.searchsorted(k1, side='right')
        length = b - a
        width = int(length.max()) if length.size else 0
        out: list[tuple[int, float, float, int]] = []
        if width <= 0:
            return [(0, math.nan, math.nan, 0)] * len(t0_ns)
        cols = np.concatenate((self._cols, np.zeros((4, 1))), axis=1)   # column -1: zeros
        j = np.arange(width)
        idx = b[:, None] - 1 - j
        idx[j >= length[:, None]] = -1
        part = cols[:, idx]                                   # (4, windows, width)
        n_bad = _add(part[[_N, _BAD]], axis=2)
        sums = part[[_SUM, _SQ]].cumsum(axis=2)[:, :, -1] + 0.0
        for ln, n, bad, s, ss in zip(length.tolist(), n_bad[0].tolist(), n_bad[1].tolist(),
                                     sums[0].tolist(), sums[1].tolist()):
            if ln <= 0:
                out.append((0, math.nan, math.nan, 0))
            elif n == 0:
                out.append((0, math.nan, math.nan, int(bad)))
            else:
                mean = s / n
                out.append((int(n), mean, math.sqrt(max(ss / n - mean * mean, 0.0)), int(bad)))
        return out


def _keys(k: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.intp]]:
    """``np.unique(k, return_inverse=True)``, without the sort when ``k`` is non-decreasing."""
    if k.size > 1 and bool((k[1:] >= k[:-1]).all()):
        new = np.empty(k.size, dtype=bool)
        new[0] = True
        np.not_equal(k[1:], k[:-1], out=new[1:])
        return k[new], np.cumsum(new, dtype=np.intp) - 1
    keys, inv = np.unique(k, return_inverse=True)
    return keys, inv.reshape(-1)
