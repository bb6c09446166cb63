"""Outlier stamps against real clock jumps, decided on the sample sequence alone.

A sensor or driver glitch can stamp one sample far from its neighbours (+3e8 s has been seen).
Taken as it is, every later, normal sample looks late and the monitor goes blind. A real clock jump
(the sensor's clock was set, a bag section was re-stamped) moves every later sample instead. The
two are told apart by what follows:

* A sample is **regular** when it is within ``tolerance_ns`` of the newest accepted stamp, either
  way (jitter and small disorder, which the resampler's ``reorder_s`` rule then handles).
* Any other sample opens a **candidate**: it is held, with the samples that continue it (each
  within ``tolerance_ns`` of the candidate's newest stamp).
* When ``confirm`` samples have continued the candidate, it is a **clock jump**: the held samples
  are released and the stream goes on from them (``jumps_forward`` or ``jumps_back``).
* When a regular sample arrives first, the candidate was an **outlier**: its samples are dropped
  and counted in ``outliers``, and the stream goes on from the last accepted stamp. A sample that
  is neither regular nor continues the candidate joins it when both are ahead of the stream
  and it is further on (a stream moving on with samples lost between, as best-effort delivery
  loses them in a burst); otherwise it makes the candidate an outlier and opens the next
  candidate itself. Whatever came before, ``confirm`` + 1 samples that continue each other are
  followed, so the guard cannot stay blind.
* At the end of the stream a candidate still undecided is dropped and counted as outliers.

Every decision is made per sample in arrival order, with state carried between calls, so the
accepted sequence (and each count) is the same however the samples are cut into pushes.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from trc_monitor.base.errors import InputError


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
    """

    def __init__(self, *, tolerance_ns: int, confirm: int, width: int) -> None:
        if tolerance_ns <= 0:
            raise InputError(f'{tolerance_ns=} must be > 0')
        if confirm < 1:
            raise InputError(f'{confirm=} must be >= 1')
        self.tolerance_ns, self.confirm, self.width = int(tolerance_ns), int(confirm), width
        self._ref: int | None = None        # newest accepted stamp
        self._held_t: list[int] = []
        self._held_x: list[NDArray[np.float64]] = []
        self._held_max = 0
        self.outliers = 0
        self.jumps_forward = 0
        self.jumps_back = 0
        self.back_pending = False           # a backward jump was just followed (core resets)

    @property
    def holding(self) -> int:
        """Samples held in an undecided candidate."""
        return len(self._held_t)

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
            if not self._held_t and self._ref is not None:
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
        # a held row is copied: ``row`` may be a view of the caller's array
        tol = self.tolerance_ns
        if self._held_t:
            if abs(s - self._held_max) <= tol:
                self._held_t.append(s)
                self._held_x.append(row.copy())
                self._held_max = max(self._held_max, s)
                if len(self._held_t) > self.confirm:
                    self._accept_held(out)
                return
            if self._ref is not None and abs(s - self._ref) <= tol:
                self.outliers += len(self._held_t)          # the stream went on: outliers
                self._held_t, self._held_x = [], []
                self._regular(s, row, out)
                return
            if self._ref is not None and self._held_t[0] > self._ref and s > self._held_max:
                # further on than a candidate ahead of the stream: one stream moving on with
                # samples lost between (best-effort delivery in a burst), held as one
                self._held_t.append(s)
                self._held_x.append(row.copy())
                self._held_max = s
                if len(self._held_t) > self.confirm:
                    self._accept_held(out)
                return
            # neither: the candidate was an outlier, and this sample opens the next one (so a
            # stream that moved on is followed after ``confirm`` samples whatever came before
            # it; keeping the old candidate instead left the guard blind for good when two
            # gaps fell within ``confirm`` samples, as message loss in a burst gives)
            self.outliers += len(self._held_t)
            self._held_t, self._held_x = [s], [row.copy()]
            self._held_max = s
            return
        if self._ref is None:
            self._held_t, self._held_x, self._held_max = [s], [row.copy()], s
            return
        if abs(s - self._ref) <= tol:
            self._regular(s, row, out)
            return
        self._held_t, self._held_x, self._held_max = [s], [row.copy()], s

    def _regular(self, s: int, row: NDArray[np.float64],
                 out: list[tuple[NDArray[np.int64], NDArray[np.float64], bool]]) -> None:
        out.append((np.array([s], np.int64), row.reshape(1, self.width), False))
        self._ref = s if self._ref is None else max(self._ref, s)

    def _accept_held(self, out: list[tuple[NDArray[np.int64], NDArray[np.float64], bool]]
                     ) -> None:
        t = np.array(self._held_t, np.int64)
        x = np.array(self._held_x, np.float64).reshape(t.size, self.width)
        back = False
        if self._ref is not None:
            if self._held_t[0] > self._ref:
                self.jumps_forward += 1
            else:
                self.jumps_back += 1
                back = True
        out.append((t, x, back))
        self._ref = self._held_max
        self._held_t, self._held_x = [], []

    def flush(self) -> list[tuple[NDArray[np.int64], NDArray[np.float64], bool]]:
        """End of stream. A candidate not yet confirmed is dropped and counted as outliers
        (fewer than ``confirm`` samples after it; a stream that sorts its messages by stamp
        puts a far-future stamp last); only a stream that never had an accepted sample keeps
        its held samples."""
        out: list[tuple[NDArray[np.int64], NDArray[np.float64], bool]] = []
        if self._held_t and self._ref is None:
            self._accept_held(out)
        elif self._held_t:
            self.outliers += len(self._held_t)
            self._held_t, self._held_x = [], []
        return out


def imu_guard(fs_hz: float, reorder_s: float) -> StampGuard:
    """The IMU rule: tolerance ``reorder_s`` + 2 periods, ``confirm`` = max(4, 10 ms of samples).

    docs/comfort-core.md gives the reasons.
    """
    period_ns = 1e9 / fs_hz
    return StampGuard(tolerance_ns=int(round(reorder_s * 1e9 + 2 * period_ns)),
                      confirm=max(4, int(np.ceil(0.01 * fs_hz))), width=3)


def odom_guard(odom_timeout_s: float) -> StampGuard:
    """The odometry rule: tolerance ``odom_timeout_s``, ``confirm`` = 3 samples."""
    return StampGuard(tolerance_ns=int(round(odom_timeout_s * 1e9)), confirm=3, width=2)
