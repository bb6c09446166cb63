"""Parallel 1-D columns appended at the end and cut at the front, in buffers that double.

A stream of position fixes is kept as a few columns (stamps, chainages, speeds) of which the
newest are added one push at a time and the oldest dropped. Concatenating onto plain arrays
copies all that is kept on every push, so a push costs more the longer the history (minutes of
fixes while a train stands in a segment, or while the IMU is silent). Here the kept rows are a
slice ``[lo:hi]`` of buffers that grow by doubling: a push copies only its own rows, except
when the buffers are full, when the kept rows move to the front (or to buffers twice as large).
The cost per row added is constant on average, whatever is kept.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, DTypeLike, NDArray

#: rows a new set of columns has room for
START_ROWS = 64


class Columns:
    """Columns of one length: :meth:`append` rows at the end, :meth:`drop` rows at the front.

    :meth:`views` gives the kept rows as arrays that share the buffers: valid until the next
    :meth:`append` (which may move or replace the buffers), so take them again after one.
    """

    def __init__(self, *dtypes: DTypeLike) -> None:
        if not dtypes:
            raise ValueError('Columns needs at least one dtype')
        self._bufs: list[NDArray] = [np.empty(START_ROWS, d) for d in dtypes]
        self._lo = self._hi = 0

    def __len__(self) -> int:
        return self._hi - self._lo

    def append(self, *cols: ArrayLike) -> None:
        """Add rows: one 1-D array per column, all of one length, each of a dtype that casts
        safely to its column's (an int64 column refuses floats; a float64 one takes ints).
        No rows (empty arrays of any dtype) is nothing to add."""
        bufs = self._bufs
        if len(cols) != len(bufs):
            raise ValueError(f'{len(cols)} columns given, {len(bufs)} kept')
        arrs = [np.asarray(c) for c in cols]
        m = arrs[0].shape[0] if arrs[0].ndim == 1 else -1
        for a in arrs:
            if a.ndim != 1 or a.shape[0] != m:
                raise ValueError(f'the columns must be 1-D of one length: '
                                 f'{[x.shape for x in arrs]}')
        if not m:
            return
        for a, buf in zip(arrs, bufs):
            if a.dtype != buf.dtype and not np.can_cast(a.dtype, buf.dtype, 'safe'):
                raise ValueError(f'a column of {a.dtype} cannot be kept as {buf.dtype}')
        lo, hi = self._lo, self._hi
        size = bufs[0].size
        if hi + m > size:                  # move the kept rows to the front, or grow
            n = hi - lo
            grown = max(size, 2 * (n + m))
            for i, old in enumerate(bufs):
                new = np.empty(grown, old.dtype) if grown > size else old
                new[:n] = old[lo:hi]       # an overlapping move is safe in numpy
                bufs[i] = new
            self._lo, hi = 0, n
        for buf, a in zip(bufs, arrs):
            buf[hi:hi + m] = a
        self._hi = hi + m

    def append_one(self, *values: int | float) -> None:
        """Add one row: a number per column, refused where :meth:`append` refuses the same
        value as a one-element array (numpy's safe casting from the value's own dtype)."""
        bufs = self._bufs
        if len(values) != len(bufs):
            raise ValueError(f'{len(values)} columns given, {len(bufs)} kept')
        for x, buf in zip(values, bufs):
            kind = np.asarray(x).dtype
            if kind != buf.dtype and not np.can_cast(kind, buf.dtype, 'safe'):
                raise ValueError(f'a column of {kind} cannot be kept as {buf.dtype}: {x!r}')
        if self._hi + 1 > bufs[0].size:
            self.append(*[np.array([x], buf.dtype) for x, buf in zip(values, bufs)])
            return
        hi = self._hi
        for x, buf in zip(values, bufs):
            buf[hi] = x
        self._hi = hi + 1

    def drop(self, k: int) -> None:
        """Drop the ``k`` oldest rows (an integer, 0 <= k <= len(self))."""
        if not isinstance(k, (int, np.integer)) or isinstance(k, bool) or not 0 <= k <= len(self):
            raise ValueError(f'{k=} must be >= 0 and <= {len(self)} (the rows kept)')
        self._lo += k

    def views(self) -> tuple[NDArray, ...]:
        """The kept rows of each column (views of the buffers, oldest first)."""
        lo, hi = self._lo, self._hi
        return tuple(b[lo:hi] for b in self._bufs)


__all__ = ['Columns', 'START_ROWS']
