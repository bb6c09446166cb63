"""Outlier stamps against real clock jumps, decided on the sample sequence alone.

A sensor or driver glitch can stamp one sample far from its neighbours (+3e8 s has been seen).
Taken as it is, every later, normal sample looks late and the monitor goes blind. A real clock jump
(the sensor's clock was set, a bag section was re-stamped) moves every later sample instead. The
two are told apart by what follows:

* A sample is **regular** when it is within ``tolerance_ns`` of the newest accepted stamp, either
  way (jitter and small disorder, which the resampler's ``reorder_s`` rule then handles). A
  regular sample ends every candidate: their samples were **outliers**, dropped and counted in
  ``outliers``, and the stream goes on from the last accepted stamp.
* Any other sample is held in a **candidate**, a run of samples that continue each other: it
  joins a candidate whose newest stamp it is within ``tolerance_ns`` of. A candidate is
  confirmed by samples that move it on: when ``confirm`` samples after its first have each been
  later than the one that joined it before them, it is a **clock jump**: its samples are
  released and the stream goes on from them (``jumps_back``, or ``jumps_forward``; a step
  forward of at most ``max_step_ns`` is samples lost in transport, not a clock that moved, and
  counts in ``holes`` instead). A repeated stamp (an unset ``header.stamp`` is 0 on every
  message) joins but confirms nothing.
* A sample further on than a candidate ahead of the stream, by at most ``max_step_ns``, may be
  the stream after samples lost between (best-effort delivery loses them in bursts): it starts
  a **branch**, the candidate's samples and it, with the candidate's count of moves and one
  more, while the candidate stays as it was. Only a sample within the tolerance confirms, so a
  glitch (one stamp ahead by at most ``max_step_ns``) never confirms a candidate, and the
  stream that goes on behind it still continues the candidate; a stream that loses a few
  samples every few is followed across its holes, and its held samples go out once, with the
  candidate or branch confirmed. No branch starts before the first sample is accepted.
* A sample that continues no candidate opens its own. At most two candidates (branches
  included) are held: the one continued least recently goes first, its own samples counted as
  outliers; one holds at most ``4 (confirm + 1)`` samples, its oldest counted out beyond that.
  So one glitch does not take the place of the stream beside it, and ``confirm`` + 1 samples
  that continue each other, each later than the one before, are followed whatever came before
  and between them: the guard cannot stay blind.
* At the end of the stream the candidates still undecided are dropped and counted as outliers.

Every decision is made per sample in arrival order, with state carried between calls, so the
accepted sequence (and each count) is the same however the samples are cut into pushes.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from trc_monitor.base.errors import InputError


class _Run:
    """One candidate: the arrival numbers of its samples (oldest first), its first and newest
    stamps, the samples that moved it on since it was opened or branched, and when (in samples
    seen) it was last continued."""

    __slots__ = ('idx', 'first', 'newest', 'last', 'moved', 'seen')

    def __init__(self, idx: list[int], first: int, newest: int, seen: int,
                 moved: int = 1) -> None:
        self.idx, self.first, self.newest, self.last = idx, first, newest, newest
        self.moved, self.seen = moved, seen


class StampGuard:
    """Filters ``(t_ns, payload rows)`` in arrival order; see the module docstring.

    Parameters
    ----------
    tolerance_ns : int
        Largest step from the newest accepted stamp that is taken as regular.
    confirm : int
        Samples, each later than the one before it in a candidate, that confirm it as a jump.
    width : int
        Payload columns (3 for accelerations, 2 for speed and pose).
    max_step_ns : int, optional
        Largest step forward from a candidate ahead of the stream that branches it (samples
        lost between); default ``tolerance_ns`` (no branches), and never less.
    """

    #: Candidates held at once: the stream, and one glitch or branch beside it.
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
        self.hold_max = 4 * (self.confirm + 1)       # samples one candidate holds at most
        self._ref: int | None = None        # newest accepted stamp
        self._runs: list[_Run] = []         # the candidates
        self._held: dict[int, tuple[int, NDArray[np.float64]]] = {}   # number: stamp, row
        self._seen = 0                      # samples decided one at a time
        self.outliers = 0
        self.jumps_forward = 0
        self.jumps_back = 0
        self.holes = 0                      # steps forward of at most max_step_ns, followed

    @property
    def holding(self) -> int:
        """Samples held in undecided candidates."""
        return len(self._held)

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
                # fast path: the regular prefix, against the running newest accepted stamp,
                # scanned in blocks that double from 64 (a stream where every other sample
                # is odd costs 64 a sample, not the rest of the batch)
                j, ref, block = i, self._ref, 64
                while j < n:
                    part = t[j:j + block]
                    newest = np.maximum.accumulate(np.concatenate(([ref], part)))
                    odd = np.flatnonzero(np.abs(part - newest[:-1]) > tol)
                    if odd.size:
                        ref = int(newest[int(odd[0])])
                        j += int(odd[0])
                        break
                    ref, j, block = int(newest[-1]), j + part.size, 2 * block
                if j > i:
                    out.append((t[i:j], x[i:j], False))
                    self._ref = ref
                i = j
                if i >= n:
                    break
            self._one(int(t[i]), x[i], out)
            i += 1
        return out

    def _one(self, s: int, row: NDArray[np.float64],
             out: list[tuple[NDArray[np.int64], NDArray[np.float64], bool]]) -> None:
        # in this order: the stream continued (a regular sample), a candidate continued within
        # the tolerance, a candidate ahead of the stream branched, a new candidate
        self._seen += 1
        tol, ref = self.tolerance_ns, self._ref
        if ref is not None and abs(s - ref) <= tol:
            self.outliers += len(self._held)            # the stream went on: outliers
            self._runs, self._held = [], {}
            self._regular(s, row, out)
            return
        i = self._seen
        self._held[i] = (s, row.copy())                  # ``row`` may be a view of the caller's
        near = [r for r in self._runs if abs(s - r.newest) <= tol]
        if near:
            run = max(near, key=lambda r: (r.moved, r.seen))
            run.idx.append(i)
            run.seen, run.newest = i, max(run.newest, s)
            moved, run.last = s > run.last, s
            if moved:
                run.moved += 1
                if run.moved > self.confirm:
                    self._accept(run, out)
                    return
            self._bound(run)
            return
        ahead = [] if ref is None else [
            r for r in self._runs if r.first > ref and r.newest < s <= r.newest + self.max_step_ns]
        if ahead:
            base = max(ahead, key=lambda r: (len(r.idx), r.seen))
            run = _Run(base.idx + [i], base.first, s, i, moved=base.moved + 1)
        else:
            run = _Run([i], s, s, i)
        self._runs.append(run)
        if len(self._runs) > self.CANDIDATES:           # the one continued least recently
            self._runs.remove(min(self._runs, key=lambda r: (r.seen, len(r.idx))))
        self._bound(run)

    def _bound(self, run: _Run) -> None:
        """At most ``hold_max`` samples in ``run``; samples no candidate holds are outliers."""
        if len(run.idx) > self.hold_max:
            del run.idx[:len(run.idx) - self.hold_max]
        kept = set().union(*(r.idx for r in self._runs))
        if len(kept) < len(self._held):
            gone = [k for k in self._held if k not in kept]
            self.outliers += len(gone)
            for k in gone:
                del self._held[k]

    def _regular(self, s: int, row: NDArray[np.float64],
                 out: list[tuple[NDArray[np.int64], NDArray[np.float64], bool]]) -> None:
        out.append((np.array([s], np.int64), row.reshape(1, self.width), False))
        self._ref = s if self._ref is None else max(self._ref, s)

    def _accept(self, run: _Run, out: list[tuple[NDArray[np.int64], NDArray[np.float64], bool]]
                ) -> None:
        t = np.array([self._held[k][0] for k in run.idx], np.int64)
        x = np.array([self._held[k][1] for k in run.idx], np.float64).reshape(t.size, self.width)
        back = False
        if self._ref is not None:
            if run.first > self._ref:
                # a candidate is more than tolerance_ns from the stream, so with no branches
                # (max_step_ns == tolerance_ns) every step forward is a jump
                if run.first - self._ref <= self.max_step_ns:
                    self.holes += 1
                else:
                    self.jumps_forward += 1
            else:
                self.jumps_back += 1
                back = True
        self.outliers += len(self._held) - len(run.idx)
        self._runs, self._held = [], {}
        out.append((t, x, back))
        self._ref = run.newest

    def flush(self) -> list[tuple[NDArray[np.int64], NDArray[np.float64], bool]]:
        """End of stream. Candidates not yet confirmed are dropped and counted as outliers
        (fewer than ``confirm`` samples after them; a stream that sorts its messages by stamp
        puts a far-future stamp last); only a stream that never had an accepted sample keeps
        the candidate moved on furthest."""
        out: list[tuple[NDArray[np.int64], NDArray[np.float64], bool]] = []
        if self._runs and self._ref is None:
            self._accept(max(self._runs, key=lambda r: (r.moved, len(r.idx), r.seen)), out)
        self.outliers += len(self._held)
        self._runs, self._held = [], {}
        return out


def imu_guard(fs_hz: float, reorder_s: float, max_gap_s: float = 0.05) -> StampGuard:
    """The IMU rule: tolerance ``reorder_s`` + 2 periods, ``confirm`` = max(4, 10 ms of samples),
    a branch's step up to ``max_gap_s`` (the longest hole the grid fills with valid windows).

    docs/comfort-core.md gives the reasons.
    """
    period_ns = 1e9 / fs_hz
    tol = int(round(reorder_s * 1e9 + 2 * period_ns))
    return StampGuard(tolerance_ns=tol, confirm=max(4, int(np.ceil(0.01 * fs_hz))), width=3,
                      max_step_ns=max(tol, int(round(max_gap_s * 1e9))))


def odom_guard(odom_timeout_s: float) -> StampGuard:
    """The odometry rule: tolerance ``odom_timeout_s``, ``confirm`` = 3 samples."""
    return StampGuard(tolerance_ns=int(round(odom_timeout_s * 1e9)), confirm=3, width=2)
