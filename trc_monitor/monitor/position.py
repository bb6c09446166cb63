"""Speed and chainage from odometry fixes, by pose or by integrated speed.

Chainage is ``start_chainage_m + direction * s`` where ``s`` is either the odometry pose's x
(``'pose_x'``: the odometry frame's x axis laid along the track) or the integral of the forward
speed over the fix stamps (``'speed'``, trapezoidal rule). Speed is the magnitude of the twist's
forward component. Fixes come with integer-ns stamps; no clock is read.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import get_args

import numpy as np
from numpy.typing import NDArray

from trc_monitor.base.columns import Columns
from trc_monitor.base.enums import ChainageSource
from trc_monitor.base.errors import InputError
from trc_monitor.base.validate import choice

CHAINAGE_SOURCES: tuple[ChainageSource, ...] = get_args(ChainageSource)
#: a pose step up to this much beyond twice the travel at the fixes' speeds still says which
#: way the train moves (pose noise); a larger one (a wrap, a reset) does not [m]
STEP_SLACK_M = 1.0


@dataclass(frozen=True, kw_only=True)
class PositionSettings:
    """Where chainage comes from, and from what origin and direction.

    ``pose_x`` or integrated ``speed``, the chainage at zero [m], the direction (1 or -1) and how
    long fixes are kept [s].
    """

    source: ChainageSource = 'pose_x'
    start_chainage_m: float = 0.0
    direction: int = 1
    history_s: float = 30.0      # fixes kept for window speed and chainage look-ups

    def __post_init__(self) -> None:
        choice('chainage_source', self.source, CHAINAGE_SOURCES)
        if not math.isfinite(self.start_chainage_m):
            raise InputError(f'start_chainage_m={self.start_chainage_m!r} must be finite')
        if self.direction not in (1, -1):
            raise InputError(f'chainage_direction={self.direction!r} must be 1 or -1')


@dataclass(frozen=True)
class Fix:
    """One odometry fix: stamp [ns], chainage [m] and forward speed [m/s]."""

    t_ns: int
    chainage_m: float
    speed_mps: float


@dataclass(frozen=True, eq=False)
class Fixes:
    """The fixes one push accepted, and the points the segment accumulator places samples by.

    ``t_ns``, ``chainage_m``, ``speed_mps``: the accepted fixes. ``place_t_ns`` and
    ``place_chainage_m``: the same fixes, and before each fix whose pose step no travel at the
    fixes' speeds explains (a pose that wraps or is reset: :meth:`PositionTracker._keep`) one
    more point 1 ns before it, at the chainage the fix before reached by then at its rate. A
    sample between two such fixes is then placed the way :meth:`PositionTracker.chainage_at`
    places a window, moved on from the fix before, and not on a line through the jump (which
    crossed every segment between the two chainages in one odometry period).
    """

    t_ns: NDArray[np.int64]
    chainage_m: NDArray[np.float64]
    speed_mps: NDArray[np.float64]
    place_t_ns: NDArray[np.int64]
    place_chainage_m: NDArray[np.float64]


class PositionTracker:
    """Turns odometry samples into chainage fixes and answers look-ups by stamp.

    The fixes of the last ``history_s`` are kept as arrays, and those from ``hold_from_ns`` on
    (set by the core: what a result still to come may read), at most ``hold_limit_s`` back. A
    look-up is a binary search, and a batch of samples (:meth:`push_many`, the replay's path)
    costs one array operation.
    """

    def __init__(self, settings: PositionSettings, *, hold_limit_s: float = 0.0) -> None:
        self.settings = settings
        #: fixes from this stamp on are kept beyond ``history_s`` (an open traverse's start,
        #: whose speed is taken over its fixes when it closes), at most ``hold_limit_s`` back
        self.hold_from_ns: int | None = None
        self._hold_limit_ns = int(hold_limit_s * 1e9)
        # the fixes kept (stamp, chainage, |speed|, the chainage's rate for look-ups between
        # fixes) in buffers that grow by doubling, so adding a fix costs the same however many
        # are kept (a traverse may hold minutes of them)
        self._cols = Columns(np.int64, np.float64, np.float64, np.float64)
        self._t, self._c, self._v, self._r = self._cols.views()
        self._s = 0.0
        self.rejected = 0      # non-finite or out-of-order odometry samples, counted

    def push(self, t_ns: int, *, speed_mps: float, pose_x_m: float) -> Fix | None:
        """Add one odometry sample; return its fix, or None when it was rejected (counted)."""
        t, c, v = self.push_many(np.array([t_ns], np.int64), np.array([speed_mps], float),
                                 np.array([pose_x_m], float))
        return Fix(int(t[0]), float(c[0]), float(v[0])) if t.size else None

    def push_many(self, t_ns: NDArray[np.int64], speed_mps: NDArray[np.float64],
                  pose_x_m: NDArray[np.float64]
                  ) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
        """Add samples in arrival order; return the accepted fixes (t_ns, chainage_m, speed).

        A sample is rejected (and counted) when a value is not finite or its stamp is not later
        than every stamp accepted before it, exactly as one :meth:`push` after another.
        """
        f = self.push_fixes(t_ns, speed_mps, pose_x_m)
        return f.t_ns, f.chainage_m, f.speed_mps

    def push_fixes(self, t_ns: NDArray[np.int64], speed_mps: NDArray[np.float64],
                   pose_x_m: NDArray[np.float64]) -> Fixes:
        """:meth:`push_many`, with the points the segment accumulator places samples by."""
        last = int(self._t[-1]) if self._t.size else None
        t = np.asarray(t_ns, np.int64)
        if (t.size and (last is None or t[0] > last) and bool((t[1:] > t[:-1]).all())
                and bool(np.isfinite(speed_mps).all()) and bool(np.isfinite(pose_x_m).all())):
            # the usual case, every sample kept: finite, each stamp later than all before
            return self._keep(t, np.asarray(speed_mps, float), np.asarray(pose_x_m, float))
        ok = np.isfinite(speed_mps) & np.isfinite(pose_x_m)
        if ok.any():
            # later than everything accepted before: the running max of earlier accepted stamps
            prev = np.where(ok, t, np.iinfo(np.int64).min)
            first = np.array([np.iinfo(np.int64).min if last is None else last], np.int64)
            before = np.maximum.accumulate(np.concatenate((first, prev[:-1])))
            ok &= t > before
        self.rejected += int(np.count_nonzero(~ok))
        return self._keep(t[ok], np.asarray(speed_mps, float)[ok],
                          np.asarray(pose_x_m, float)[ok])

    def _keep(self, t: NDArray[np.int64], speed: NDArray[np.float64],
              pose: NDArray[np.float64]) -> Fixes:
        """Add accepted samples (stamps, forward speed, pose x) as fixes; return them.

        A fix keeps the chainage's rate for look-ups after it (:meth:`chainage_at`). On
        ``speed``, where the chainage integrates |speed|, it is ``direction`` times |speed|.
        On ``pose_x`` it is |speed| in the direction the chainage moved from the fix before
        (so a train that reverses moves back along the chainage, whichever way its
        ``base_link`` faces in the odometry frame); where that step says nothing (the first
        fix, no step, or a step no travel at that speed explains: a pose that wraps or is
        reset, beyond twice the distance at the faster of the two speeds plus
        :data:`STEP_SLACK_M`) it is ``direction`` times the signed twist, REP 105's forward
        motion along +x of the odometry frame. A step beyond that reach is a jump: the
        samples before it are placed from the fix before (:class:`Fixes`).
        """
        if t.size == 1 and self._t.size:
            return self._keep_one(t, float(speed[0]), float(pose[0]))
        st = self.settings
        v = np.abs(speed)
        jumps = None
        if st.source == 'pose_x':
            s = pose
            rate = st.direction * speed
            c = st.start_chainage_m + st.direction * s
            if t.size:
                prev_t = np.concatenate((self._t[-1:], t[:-1]))
                prev_c = np.concatenate((self._c[-1:], c[:-1]))
                prev_v = np.concatenate((self._v[-1:], v[:-1]))
                first = 0 if self._t.size else 1          # the first fix ever: no step
                step = c[first:] - prev_c
                reach = (2.0 * np.maximum(v[first:], prev_v) * ((t[first:] - prev_t) * 1e-9)
                         + STEP_SLACK_M)
                told = (step != 0.0) & (np.abs(step) <= reach)
                rate[first:] = np.where(told, np.copysign(v[first:], step), rate[first:])
                far = (np.abs(step) > reach) & (t[first:] - prev_t > 1)
                if far.any():
                    at = np.flatnonzero(far)                 # in the steps' numbering
                    prev_r = np.concatenate((self._r[-1:], rate[:-1]))
                    jumps = (at + first, prev_t[at], prev_c[at], prev_r[at])
        else:
            rate = st.direction * v
            tt = np.concatenate((self._t[-1:], t))
            vv = np.concatenate((self._v[-1:], v))
            steps = 0.5 * (vv[1:] + vv[:-1]) * (np.diff(tt) * 1e-9)
            if not self._t.size and t.size:
                steps = np.concatenate(([0.0], steps))   # the first fix ever is at s = 0
            # summed one step at a time from the running total, as one push after another
            s = np.cumsum(np.concatenate(([self._s], steps)))[1:]
            if s.size:
                self._s = float(s[-1])
            c = st.start_chainage_m + st.direction * s
        self._cols.append(t, c, v, rate)
        self._trim()
        if jumps is None:
            return Fixes(t, c, v, t, c)
        where, t0, c0, r0 = jumps
        tb = t[where] - 1
        # where the fix before stood at tb, moved on at its rate: chainage_at's formula
        cb = c0 + r0 * (tb - t0).astype(np.float64) * 1e-9
        return Fixes(t, c, v, np.insert(t, where, tb), np.insert(c, where, cb))

    def _keep_one(self, t: NDArray[np.int64], speed: float, pose: float) -> Fixes:
        """:meth:`_keep` of one fix after others (the live node's case), in Python floats: the
        same operations on the same numbers, without a dozen numpy calls on one element."""
        st = self.settings
        t0 = int(t[0])
        v = abs(speed)
        t_prev, c_prev, v_prev = int(self._t[-1]), float(self._c[-1]), float(self._v[-1])
        r_prev = float(self._r[-1])
        jump = False
        if st.source == 'pose_x':
            c = st.start_chainage_m + st.direction * pose
            rate = st.direction * speed
            step = c - c_prev
            reach = 2.0 * max(v, v_prev) * ((t0 - t_prev) * 1e-9) + STEP_SLACK_M
            if step != 0.0 and abs(step) <= reach:
                rate = math.copysign(v, step)
            jump = abs(step) > reach and t0 - t_prev > 1
        else:
            self._s = self._s + 0.5 * (v_prev + v) * ((t0 - t_prev) * 1e-9)
            c = st.start_chainage_m + st.direction * self._s
            rate = st.direction * v
        self._cols.append_one(t0, c, v, rate)
        self._trim()
        ca, va = np.array([c]), np.array([v])
        if not jump:
            return Fixes(t, ca, va, t, ca)
        tb = t0 - 1
        cb = c_prev + r_prev * (tb - t_prev) * 1e-9
        return Fixes(t, ca, va, np.array([tb, t0], np.int64), np.array([cb, c]))

    def _trim(self) -> None:
        """Take the views again, and drop the fixes no look-up may need (class text)."""
        st = self.settings
        self._t, self._c, self._v, self._r = self._cols.views()
        if self._t.size > 2:
            newest = int(self._t[-1])
            horizon = newest - int(st.history_s * 1e9)
            if self.hold_from_ns is not None:
                horizon = min(horizon, max(self.hold_from_ns, newest - self._hold_limit_ns))
            # drop fixes older than the horizon, keeping the last one before it
            cut = int(np.searchsorted(self._t, horizon, side='left')) - 1
            cut = min(cut, self._t.size - 2)
            if cut > 0:
                self._cols.drop(cut)
                self._t, self._c, self._v, self._r = self._cols.views()

    def chainage_at(self, t_ns: int) -> float | None:
        """Chainage at ``t_ns`` from the last fix at or before it, moved on at its rate (its
        speed, the way the train moves along the chainage: :meth:`_keep`).

        Only fixes stamped at or before ``t_ns`` are used, so the answer does not depend on
        whether later fixes have arrived yet (live and replay agree).
        """
        k = self._last_before(t_ns)
        if k is None:
            return None
        return float(self._c[k] + self._r[k] * (t_ns - int(self._t[k])) * 1e-9)

    def speed_over(self, t0_ns: int, t1_ns: int) -> tuple[float, float, float] | None:
        """(mean, min, max) speed of the fixes in [t0, t1], else of the last one before t1."""
        a = int(self._t.searchsorted(t0_ns, side='left'))
        b = int(self._t.searchsorted(t1_ns, side='right'))
        if b > a:
            inside = self._v[a:b]
            # the mean as ndarray.mean takes it: the (pairwise) sum divided by the count
            return (float(np.add.reduce(inside)) / (b - a), float(np.minimum.reduce(inside)),
                    float(np.maximum.reduce(inside)))
        k = self._last_before(t1_ns)
        if k is None:
            return None
        v = float(self._v[k])
        return v, v, v

    def windows(self, t0_ns: list[int], t1_ns: list[int]
                ) -> tuple[list[float | None], list[tuple[float, float, float] | None]]:
        """``[chainage_at(t1) ...]`` and ``[speed_over(t0, t1) ...]`` of several windows at once.

        The same numbers: the binary searches for every window in one call, the chainage
        formula as one array expression of the same operations in the same order, and the
        mean of each window's speeds with the sum :meth:`speed_over` takes (min and max are
        exact whatever the grouping).
        """
        t_arr, c_arr, v_arr, r_arr = self._t, self._c, self._v, self._r
        t1 = np.array(t1_ns, np.int64)
        a = t_arr.searchsorted(np.array(t0_ns, np.int64), side='left')
        b = t_arr.searchsorted(t1, side='right')
        k = np.maximum(b - 1, 0)
        if t_arr.size:
            chain = (c_arr[k] + r_arr[k] * (t1 - t_arr[k]).astype(np.float64)
                     * 1e-9).tolist()
        else:
            chain = [0.0] * t1.size
        chains: list[float | None] = []
        speeds: list[tuple[float, float, float] | None] = []
        # min and max of every window in one call each (exact in any grouping): the windows'
        # bounds as pairs of reduceat indices, over the speeds with one more element so that
        # an end may be the last index
        bounds = np.empty(2 * a.size, dtype=np.intp)
        bounds[0::2] = a
        bounds[1::2] = b
        vv = np.append(v_arr, 0.0)
        lows = np.minimum.reduceat(vv, bounds)[0::2].tolist() if v_arr.size else []
        highs = np.maximum.reduceat(vv, bounds)[0::2].tolist() if v_arr.size else []
        add = np.add.reduce
        for i, (ai, bi, ci) in enumerate(zip(a.tolist(), b.tolist(), chain)):
            if bi <= 0:
                chains.append(None)
                speeds.append(None)
                continue
            chains.append(ci)
            if bi > ai:
                speeds.append((float(add(v_arr[ai:bi])) / (bi - ai), lows[i], highs[i]))
            else:
                last = float(v_arr[bi - 1])
                speeds.append((last, last, last))
        return chains, speeds

    def _last_before(self, t_ns: int) -> int | None:
        k = int(self._t.searchsorted(t_ns, side='right')) - 1
        return k if k >= 0 else None
