"""Outlier stamps against real clock jumps, decided on the sample sequence alone.

A sensor or driver glitch can stamp one sample far from its neighbours (+3e8 s has been seen).
Taken as it is, every later, normal sample looks late and the monitor goes blind. A real clock jump
(the sensor's clock was set, a bag section was re-stamped) moves every later sample instead. The
two are told apart by what follows:

* A sample is **regular** when it is within ``tolerance_ns`` of the newest accepted stamp, either
  way (jitter and small disorder, which the resampler's ``reorder_s`` rule then handles).
* Any other sample is held in a **candidate**: a run of samples each continuing the one before
  it, within ``tolerance_ns`` of the candidate's newest stamp or further on by at most
  ``max_step_ns`` (a stream moving on with samples lost between, as best-effort delivery loses
  them in a burst). Up to two candidates are held at once, so one glitch stamp does not take
  the place of the stream that goes on beside it. A sample that continues no candidate opens
  its own; when two are held already, the shorter of them (of two alike, the one continued
  least recently) is dropped first and its samples counted in ``outliers``.
* When ``confirm`` samples have continued a candidate, it is a **clock jump**: its samples are
  released and the stream goes on from them (``jumps_forward`` or ``jumps_back``); the other
  candidate's samples are outliers.
* When a regular sample arrives first, the candidates were **outliers**: their samples are
  dropped and counted in ``outliers``, and the stream goes on from the last accepted stamp.
  Whatever came before, ``confirm`` + 1 samples that continue each other are followed, and
  samples of another kind between them (an unset stamp every few messages) do not stop that,
  so the guard cannot stay blind.
* At the end of the stream the candidates still undecided are dropped and counted as outliers.

Every decision is made per sample in arrival order, with state carried between calls, so the
accepted sequence (and each count) is the same however the samples are cut into pushes.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from trc_monitor.base.errors import InputError


class _Run:
    """One candidate: its stamps and rows in arrival order, its newest stamp, and when (in
    samples seen) it was last continued."""

    __slots__ = ('t', 'x', 'newest', 'seen')

    def __init__(self, s: int, row: NDArray[np.float64], seen: int) -> None:
        self.t, self.x, self.newest, self.seen = [s], [row.copy()], s, seen

    def add(self, s: int, row: NDArray[np.float64], seen: int) -> None:
        self.t.append(s)
        self.x.append(row.copy())
        self.newest, self.seen = max(self.newest, s), seen


class StampGuard:
    """Filters ``(t_ns, payload rows)`` in arrival order; see the module docstring.

    Parameters
    ----------
    tolerance_ns : int
        Largest step from the newest accepted stamp that is taken as regular.
    confirm : int
        Samples that must continue a candidate before it is followed as a clock jump.
    width : int
        Payload columns (3 for accelerations, 2 for speed and pose).
    max_step_ns : int, optional
        Largest step forward from a candidate's newest stamp that still continues it
        (samples lost between); default ``tolerance_ns``, and never less.
    """

    #: Candidates held at once: the stream, and one glitch beside it.
    CANDIDATES = 2

    def __init__(self, *, tolerance_ns: int, confirm: int, width: int,
                 max_step_ns: int | None = None) -> None:
        if tolerance_ns <= 0:
            raise InputError(f'{tolerance_ns=} must be > 0')
        if confirm < 1:
            raise InputError(f'{confirm=} must be >= 1')
        if max_step_ns is not None and max_step_ns < tolerance_ns:
            raise InputError(f'{max_step_ns=} must be >= {tolerance_ns=}')
        self.tolerance_ns, self.confirm, self.width = int(tolerance_ns), int(confirm), width
        self.max_step_ns = int(tolerance_ns if max_step_ns is None else max_step_ns)
        self._ref: int | None = None        # newest accepted stamp
        self._runs: list[_Run] = []         # the candidates, oldest opened first
        self._seen = 0                      # samples decided one at a time (for the order)
        self.outliers = 0
        self.jumps_forward = 0
        self.jumps_back = 0
        self.back_pending = False           # a backward jump was just followed (core resets)

    @property
    def holding(self) -> int:
        """Samples held in undecided candidates."""
        return sum(len(r.t) for r in self._runs)

    @property
    def newest_ns(self) -> int | None:
        """The newest accepted stamp (None before the first)."""
        return self._ref

    def push(self, t_ns: NDArray[np.int64], x: NDArray[np.float64]
             ) -> list[tuple[NDArray[np.int64], NDArray[np.float64], bool]]:
        """Filter one batch; return the accepted runs ``(t, rows, after_backward_jump)``.

        A run flagged True starts after a backward clock jump: the samples before it are done
        with and the consumer starts a new stream for it.
        """
        out: list[tuple[NDArray[np.int64], NDArray[np.float64], bool]] = []
        t = np.asarray(t_ns, np.int64)
        x = np.asarray(x, np.float64).reshape(t.size, self.width)
        i, n, tol = 0, t.size, self.tolerance_ns
        while i < n:
            if not self._runs and self._ref is not None:
                if i == 0 and n > 1 and self._ref <= t[0] <= self._ref + tol:
                    step = t[1:] - t[:-1]
                    if step.min() >= 0 and step.max() <= tol:
                        # in order, each stamp within tol of the one before (so of the
                        # newest accepted): every sample is regular
                        out.append((t, x, False))
                        self._ref = int(t[-1])
                        break
                # fast path: the regular prefix, against the running newest accepted stamp
                first = np.array([self._ref], np.int64)
                newest = np.maximum.accumulate(np.concatenate((first, t[i:])))[:-1]
                odd = np.flatnonzero(np.abs(t[i:] - newest) > tol)
                j = n if odd.size == 0 else i + int(odd[0])
                if j > i:
                    out.append((t[i:j], x[i:j], False))
                    self._ref = max(self._ref, int(t[i:j].max()))
                i = j
                if i >= n:
                    break
            self._one(int(t[i]), x[i], out)
            i += 1
        return out

    def _one(self, s: int, row: NDArray[np.float64],
             out: list[tuple[NDArray[np.int64], NDArray[np.float64], bool]]) -> None:
        # in this order: a candidate continued within the tolerance, the stream continued
        # (a regular sample), a candidate moved on from, a new candidate; a held row is copied
        # (``row`` may be a view of the caller's array)
        self._seen += 1
        tol = self.tolerance_ns
        on = [r for r in self._runs if abs(s - r.newest) <= tol]
        if not on:
            if self._ref is not None and abs(s - self._ref) <= tol:
                for run in self._runs:                    # the stream went on: outliers
                    self.outliers += len(run.t)
                self._runs = []
                self._regular(s, row, out)
                return
            on = [r for r in self._runs if r.newest < s <= r.newest + self.max_step_ns]
        if on:
            run = max(on, key=lambda r: (len(r.t), r.seen))   # the longest, then the latest
            run.add(s, row, self._seen)
            if len(run.t) > self.confirm:
                self._accept(run, out)
            return
        if len(self._runs) >= self.CANDIDATES:
            gone = min(self._runs, key=lambda r: (len(r.t), r.seen))
            self.outliers += len(gone.t)
            self._runs.remove(gone)
        self._runs.append(_Run(s, row, self._seen))

    def _regular(self, s: int, row: NDArray[np.float64],
                 out: list[tuple[NDArray[np.int64], NDArray[np.float64], bool]]) -> None:
        out.append((np.array([s], np.int64), row.reshape(1, self.width), False))
        self._ref = s if self._ref is None else max(self._ref, s)

    def _accept(self, run: _Run, out: list[tuple[NDArray[np.int64], NDArray[np.float64], bool]]
                ) -> None:
        t = np.array(run.t, np.int64)
        x = np.array(run.x, np.float64).reshape(t.size, self.width)
        back = False
        if self._ref is not None:
            if run.t[0] > self._ref:
                self.jumps_forward += 1
            else:
                self.jumps_back += 1
                back = True
        for other in self._runs:
            if other is not run:
                self.outliers += len(other.t)
        self._runs = []
        out.append((t, x, back))
        self._ref = run.newest

    def flush(self) -> list[tuple[NDArray[np.int64], NDArray[np.float64], bool]]:
        """End of stream. Candidates not yet confirmed are dropped and counted as outliers
        (fewer than ``confirm`` samples after them; a stream that sorts its messages by stamp
        puts a far-future stamp last); only a stream that never had an accepted sample keeps
        the longest of its candidates."""
        out: list[tuple[NDArray[np.int64], NDArray[np.float64], bool]] = []
        if self._runs and self._ref is None:
            self._accept(max(self._runs, key=lambda r: (len(r.t), r.seen)), out)
        for run in self._runs:
            self.outliers += len(run.t)
        self._runs = []
        return out


def imu_guard(fs_hz: float, reorder_s: float, restart_gap_s: float = 10.0) -> StampGuard:
    """The IMU rule: tolerance ``reorder_s`` + 2 periods, ``confirm`` = max(4, 10 ms of samples),
    a candidate's step forward up to ``restart_gap_s`` (the longest hole the grid bridges).

    docs/comfort-core.md gives the reasons.
    """
    period_ns = 1e9 / fs_hz
    tol = int(round(reorder_s * 1e9 + 2 * period_ns))
    return StampGuard(tolerance_ns=tol, confirm=max(4, int(np.ceil(0.01 * fs_hz))), width=3,
                      max_step_ns=max(tol, int(round(restart_gap_s * 1e9))))


def odom_guard(odom_timeout_s: float) -> StampGuard:
    """The odometry rule: tolerance ``odom_timeout_s``, ``confirm`` = 3 samples."""
    return StampGuard(tolerance_ns=int(round(odom_timeout_s * 1e9)), confirm=3, width=2)
