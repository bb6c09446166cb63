"""A replay's slices: the decoded streams cut by log time, and where the live node's order shows.

:func:`slices` cuts file-order blocks into consecutive stretches of recorded (log) time. The
replay hands each stretch to the core as one odometry call, then one IMU call. That is the
live node's result only where no odometry fix is needed in its own place; where one is (an
odometry outage, a clock jump, the first fixes), :class:`NodeOrder` cuts the stretch again
at that fix, so the IMU samples logged before it reach the core before it, as in the node.

Why a fix may go ahead of the IMU samples logged before it, and when not (the core's rules;
docs/bags.md, "The node's order"):

- a window takes the fixes stamped at or before its end, and a grid sample the fixes around
  its stamp, so a fix stamped later than the samples it passes changes neither;
- the odometry guard (:mod:`trc_monitor.monitor.stamps`) holds a fix that steps more than its
  tolerance from the one before, and the first fixes of a stream, until ``confirm`` more have
  followed; those fixes and the ones that decide them go in their own place;
- the segment accumulator drops the oldest samples waiting for a fix beyond
  ``max_pending_s``; a fix whose IMU before it runs nearly that far (0.1 s short of it) past
  the fix before it goes in its own place;
- the segment accumulator keeps no fix older than ``max_fix_age_s`` before the newest, so a
  sample stamped that far behind the odometry has no position; a fix that would take away the
  fixes around a sample logged before it in its piece (one the node, with the fixes logged
  before that sample, still places) goes in its own place.
"""
from __future__ import annotations

from collections.abc import Generator, Iterator
from dataclasses import dataclass
from typing import overload

import numpy as np
from numpy.typing import NDArray

from trc_monitor.base.errors import InputError
from trc_monitor.monitor.stamps import StampGuard
from trc_monitor.storage.reader import Pair
from trc_monitor.storage.records import ImuArrays, OdomArrays, Restart

_INT_MIN = np.iinfo(np.int64).min
_INT_MAX = np.iinfo(np.int64).max


@dataclass(frozen=True, kw_only=True)
class NodeOrder:
    """The core's odometry rules that decide where a slice is cut again (module docstring).

    Attributes
    ----------
    tolerance_ns : int
        The odometry guard's tolerance (``odom_timeout_s``): a larger step opens a candidate.
    confirm : int
        Fixes after a candidate that decide it (the guard's ``confirm``).
    pending_ns : int
        The segment accumulator's wait for a fix (``max_pending_s``) less a margin.
    speed_limit_mps, pose_limit_m : float
        The core drops odometry beyond these (and non-finite values) before its guard.
    fix_age_ns : int
        The segment accumulator's ``max_fix_age_s`` (0: no such rule).
    age_margin_ns : int
        The slack on that age either way: a piece is cut where a fix's push could take the
        fixes around a sample stamped ``fix_age_ns - age_margin_ns`` before it, and the oldest
        fix the accumulator keeps is looked up ``fix_age_ns + age_margin_ns`` back (a fix
        within the margin of either bound counts as at risk).
    """

    tolerance_ns: int
    confirm: int
    pending_ns: int
    speed_limit_mps: float
    pose_limit_m: float
    fix_age_ns: int = 0
    age_margin_ns: int = 0

    def __post_init__(self) -> None:
        for name in ('tolerance_ns', 'confirm', 'pending_ns'):
            if getattr(self, name) < 1:
                raise InputError(f'{name}={getattr(self, name)!r} must be >= 1')
        for name in ('fix_age_ns', 'age_margin_ns'):
            if getattr(self, name) < 0:
                raise InputError(f'{name}={getattr(self, name)!r} must be >= 0')
        if self.fix_age_ns and self.age_margin_ns >= self.fix_age_ns:
            raise InputError(f'age_margin_ns={self.age_margin_ns!r} must be < '
                             f'fix_age_ns={self.fix_age_ns!r}')


class _Cutter:
    """Where a slice is cut again. It runs its own copy of the core's odometry guard over the
    fixes, so it knows which ones the guard holds or decides with; that state carries."""

    def __init__(self, rule: NodeOrder) -> None:
        self.rule = rule
        self._guard = StampGuard(tolerance_ns=rule.tolerance_ns, confirm=rule.confirm, width=1)
        # the stamps of the fixes the core's segment accumulator keeps: each later than all
        # before it, from the last one at or before the newest less the age (its rule)
        self._kept = np.empty(0, np.int64)

    def split(self, imu: ImuArrays, odom: OdomArrays) -> Iterator[Pair]:
        """The slice as consecutive pieces, each starting at a fix that keeps its place."""
        starts = self.places(imu, odom)
        if not starts.size:
            yield imu, odom
            return
        # where each such fix goes among the IMU samples, never before the one before it: the
        # pieces are a partition of the slice in file order even where the log time goes back
        # (a recording concatenated with itself made overlapping pieces, every sample after
        # the jump fed again)
        at = np.maximum.accumulate(
            np.searchsorted(imu.log_ns, odom.log_ns[starts], side='right')).tolist()
        o_bounds = [0, *starts.tolist(), odom.log_ns.size]
        i_bounds = [0, *at, imu.log_ns.size]
        for k in range(len(o_bounds) - 1):
            i0, i1, o0, o1 = i_bounds[k], i_bounds[k + 1], o_bounds[k], o_bounds[k + 1]
            if i1 > i0 or o1 > o0:
                yield _take_imu(imu, i0, i1), _take_odom(odom, o0, o1)

    def places(self, imu: ImuArrays, odom: OdomArrays) -> NDArray[np.intp]:
        """Indices of the slice's fixes that must reach the core in their own place."""
        r, g = self.rule, self._guard
        v, x = odom.speed_mps, odom.pose_x_m
        with np.errstate(invalid='ignore'):
            used = (np.abs(v) <= r.speed_limit_mps) & (np.abs(x) <= r.pose_limit_m)
        s = odom.stamp_ns[used]
        n = s.size
        keep = np.zeros(n, bool)
        ref = np.empty(n, np.int64)           # the guard's newest accepted stamp before each
        k, tol, row = 0, r.tolerance_ns, np.zeros((1, 1))
        taken: list[NDArray[np.int64]] = []      # the fixes the guard lets through
        while k < n:
            newest = g.newest_ns
            if not g.holding and newest is not None:
                # the guard's regular run from k: each fix within the tolerance of the newest
                # accepted stamp before it, pushed at once (the guard decides it the same way)
                before = np.maximum.accumulate(np.concatenate(([newest], s[k:])))[:-1]
                odd = np.flatnonzero(np.abs(s[k:] - before) > tol)
                m = s.size - k if not odd.size else int(odd[0])
                if m:
                    ref[k:k + m] = before[:m]
                    taken += [tr for tr, _, _ in g.push(s[k:k + m], np.zeros((m, 1)))]
                    k += m
                    continue
            held = g.holding                   # one at a time: held, or deciding a hold
            ref[k] = _INT_MIN if newest is None else newest
            taken += [tr for tr, _, _ in g.push(s[k:k + 1], row)]
            keep[k] = bool(held or g.holding)
            k += 1
        if n and imu.stamp_ns.size:
            # the newest IMU stamp logged before each fix (at one log time the IMU first),
            # against the newest fix before it: far ahead, the samples waiting for a fix may
            # be dropped before this one comes
            before = np.searchsorted(imu.log_ns, odom.log_ns[used], side='right')
            top = np.maximum.accumulate(imu.stamp_ns)
            latest = top[np.maximum(before - 1, 0)]
            known = (before > 0) & (ref != _INT_MIN)
            gap = np.where(known, latest, 0) - np.where(known, ref, 0)
            keep |= known & (gap > r.pending_ns)
        if r.fix_age_ns:
            kept = self._kept_fixes(taken)
            if n and imu.stamp_ns.size:
                self._age_places(imu, odom.log_ns[used], s, ref, keep, kept)
        return np.flatnonzero(used)[keep]

    def _kept_fixes(self, taken: list[NDArray[np.int64]]) -> NDArray[np.int64]:
        """The accumulator's fix stamps with this slice's: all of them for this slice's
        look-ups, and from the last at or before the newest less the age for the next."""
        new = np.concatenate(taken) if taken else np.empty(0, np.int64)
        if new.size:
            last = int(self._kept[-1]) if self._kept.size else _INT_MIN
            new = new[new > np.maximum.accumulate(np.concatenate(([last], new[:-1])))]
        kept = np.concatenate((self._kept, new)) if new.size else self._kept
        if kept.size:
            # from the age plus the margin: the accumulator keeps these, and maybe one more
            wide = self.rule.fix_age_ns + self.rule.age_margin_ns
            horizon = max(int(kept[-1]) - wide, _INT_MIN)
            cut = max(int(np.searchsorted(kept, horizon, side='right')) - 1, 0)
            self._kept = kept[cut:]
        return kept

    def _age_places(self, imu: ImuArrays, flog: NDArray[np.int64], s: NDArray[np.int64],
                    ref: NDArray[np.int64], keep: NDArray[np.bool_],
                    kept: NDArray[np.int64]) -> None:
        """Mark in ``keep`` the fixes whose age cut would take the fixes around a sample logged
        before them in their piece: the piece's fixes go to the core at once, and the cut is
        made from the newest of them, while the node cuts from the fixes logged before the
        sample. Only samples the node still places count: stamped after the oldest fix it
        keeps then (the last in ``kept`` at or before the newest fix accepted before the
        sample less the age and its margin; long before it where the fixes have a hole), with
        slack. One
        further behind has no position either way. Usually nothing is near: one vectorised
        test, no loop."""
        r = self.rule
        ilog, ist = imu.log_ns, imu.stamp_ns
        n = s.size
        # each sample against the fixes logged after it (at one log time the IMU first)
        k_after = np.searchsorted(flog, ilog, side='left')
        before = k_after < n
        # per fix: the oldest fix the node keeps while it is the next one (then per sample)
        slack = 2 * r.tolerance_ns + 1_000_000_000
        wide = r.fix_age_ns + r.age_margin_ns  # the oldest fix kept: looked up further back
        horizon = np.maximum(ref, _INT_MIN + wide) - wide
        at = np.searchsorted(kept, horizon, side='right') - 1
        oldest = np.where(at >= 0, kept[np.maximum(at, 0)], kept[0]) if kept.size else horizon
        oldest = np.minimum(oldest, horizon)
        floor = (np.maximum(oldest, _INT_MIN + slack) - slack)[np.minimum(k_after, n - 1)]
        risk = np.where(before & (ist >= floor), ist, _INT_MAX)
        lim = s - (r.fix_age_ns - r.age_margin_ns)   # a sample of its piece before: cut
        cnt = np.searchsorted(ilog, flog, side='right')      # samples logged up to each fix
        lowest = np.minimum.accumulate(risk)
        if not (lim > np.where(cnt > 0, lowest[np.maximum(cnt - 1, 0)], _INT_MAX)).any():
            return                             # no piece can lose a sample: no cut
        low = _INT_MAX                         # the lowest stamp at risk in the piece so far
        seen = 0
        for j, (c, lj) in enumerate(zip(cnt.tolist(), lim.tolist())):
            if c > seen:
                low = min(low, int(risk[seen:c].min()))
                seen = c
            if keep[j] or lj > low:            # a fix in its own place starts a new piece
                keep[j] = True
                low = _INT_MAX


def _take_imu(a: ImuArrays, i0: int, i1: int) -> ImuArrays:
    return ImuArrays(log_ns=a.log_ns[i0:i1], stamp_ns=a.stamp_ns[i0:i1],
                     accel_mps2=a.accel_mps2[i0:i1])


def _take_odom(a: OdomArrays, i0: int, i1: int) -> OdomArrays:
    return OdomArrays(log_ns=a.log_ns[i0:i1], stamp_ns=a.stamp_ns[i0:i1],
                      pose_x_m=a.pose_x_m[i0:i1], speed_mps=a.speed_mps[i0:i1])


def _cat_imu(parts: list[ImuArrays]) -> ImuArrays:
    if len(parts) == 1:
        return parts[0]
    return ImuArrays(log_ns=np.concatenate([p.log_ns for p in parts]),
                     stamp_ns=np.concatenate([p.stamp_ns for p in parts]),
                     accel_mps2=np.concatenate([p.accel_mps2 for p in parts]))


def _cat_odom(parts: list[OdomArrays]) -> OdomArrays:
    if len(parts) == 1:
        return parts[0]
    return OdomArrays(log_ns=np.concatenate([p.log_ns for p in parts]),
                      stamp_ns=np.concatenate([p.stamp_ns for p in parts]),
                      pose_x_m=np.concatenate([p.pose_x_m for p in parts]),
                      speed_mps=np.concatenate([p.speed_mps for p in parts]))


@overload
def slices(blocks: Iterator[Pair], slice_ns: int, order: NodeOrder | None = None
           ) -> Generator[Pair, None, None]:
    ...


@overload
def slices(blocks: Iterator[Pair | Restart], slice_ns: int, order: NodeOrder | None = None
           ) -> Generator[Pair | Restart, None, None]:
    ...


def slices(blocks: Iterator[Pair | Restart], slice_ns: int, order: NodeOrder | None = None
           ) -> Generator[Pair | Restart, None, None]:
    """Re-cut file-order blocks into consecutive slices of log time ``[T, T + slice_ns)``.

    With ``order``, a slice is cut again before each fix that must keep its place among the
    IMU samples (:class:`NodeOrder`); the pieces stay consecutive. A
    :class:`~trc_monitor.storage.records.Restart` drops the blocks not yet cut and is passed
    on: the slices after it start from the stream's new beginning (and a new cutter).
    """
    cutter = _Cutter(order) if order is not None else None

    def out(si: ImuArrays, so: OdomArrays) -> Iterator[Pair]:
        if cutter is None:
            yield si, so
        else:
            yield from cutter.split(si, so)

    imu: list[ImuArrays] = []
    odom: list[OdomArrays] = []
    edge: int | None = None
    for item in blocks:
        if isinstance(item, Restart):
            imu, odom, edge = [], [], None
            cutter = _Cutter(order) if order is not None else None
            yield item
            continue
        bi, bo = item
        imu.append(bi)
        odom.append(bo)
        logs = [x.log_ns[-1] for x in (bi, bo) if x.log_ns.size]
        if not logs:
            continue
        if edge is None:
            firsts = [x.log_ns[0] for p in (imu, odom) for x in p if x.log_ns.size]
            edge = int(min(firsts)) + slice_ns
        newest = int(max(logs))
        if newest < edge:
            continue
        ai, ao = _cat_imu(imu), _cat_odom(odom)
        while newest >= edge:
            ni = int(np.searchsorted(ai.log_ns, edge, side='left'))
            no = int(np.searchsorted(ao.log_ns, edge, side='left'))
            if ni == 0 and no == 0:               # a hole in the recording: skip it at once
                edge = int(min(x.log_ns[0] for x in (ai, ao) if x.log_ns.size)) + slice_ns
                continue
            si, so = _take_imu(ai, 0, ni), _take_odom(ao, 0, no)
            ai = _take_imu(ai, ni, ai.log_ns.size)
            ao = _take_odom(ao, no, ao.log_ns.size)
            yield from out(si, so)
            edge += slice_ns
        imu, odom = [ai], [ao]
    if imu:
        yield from out(_cat_imu(imu), _cat_odom(odom))
