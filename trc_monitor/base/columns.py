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
        """Add rows: one array per column, all of one length (cast to the column's dtype)."""
        if len(cols) != len(self._bufs):
            raise ValueError(f'{len(cols)} columns given, {len(self._bufs)} kept')
        arrs = [np.asarray(c) for c in cols]
        m = arrs[0].size
        if any(a.shape != (m,) for a in arrs):
            raise ValueError(f'the columns must be 1-D of one length: '
                             f'{[a.shape for a in arrs]}')
        if not m:
            return
        n = self._hi - self._lo
        size = self._bufs[0].size
        if self._hi + m > size:            # move the kept rows to the front, or grow
            grown = max(size, 2 * (n + m))
            for i, old in enumerate(self._bufs):
                new = np.empty(grown, old.dtype) if grown > size else old
                new[:n] = old[self._lo:self._hi]     # an overlapping move is safe in numpy
                self._bufs[i] = new
            self._lo, self._hi = 0, n
        for buf, a in zip(self._bufs, arrs):
            buf[self._hi:self._hi + m] = a
        self._hi += m

    def drop(self, k: int) -> None:
        """Drop the ``k`` oldest rows (0 <= k <= len(self))."""
        if not 0 <= k <= len(self):
            raise ValueError(f'{k=} must be >= 0 and <= {len(self)} (the rows kept)')
        self._lo += k

    def views(self) -> tuple[NDArray, ...]:
        """The kept rows of each column (views of the buffers, oldest first)."""
        lo, hi = self._lo, self._hi
        return tuple(b[lo:hi] for b in self._bufs)


__all__ = ['Columns', 'START_ROWS']
