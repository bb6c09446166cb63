"""Speed and chainage from odometry fixes, by pose or by integrated speed.

Chainage is ``start_chainage_m + direction * s`` where ``s`` is either the odometry pose's x
(``'pose_x'``: the odometry frame's x axis laid along the track) or the integral of the forward
speed over the fix stamps (``'speed'``, trapezoidal rule). Speed is the magnitude of the twist's
forward component. Fixes come with integer-ns stamps; no clock is read.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from trc_monitor._validate import choice
from trc_monitor.errors import InputError

CHAINAGE_SOURCES = ('pose_x', 'speed')


@dataclass(frozen=True, kw_only=True)
class PositionSettings:
    source: str = 'pose_x'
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
    t_ns: int
    chainage_m: float
    speed_mps: float


class PositionTracker:
    """Turns odometry samples into chainage fixes and answers look-ups by stamp."""

    def __init__(self, settings: PositionSettings) -> None:
        self.settings = settings
        self.fixes: deque[Fix] = deque()
        self._s = 0.0
        self.rejected = 0      # non-finite or out-of-order odometry samples, counted

    def push(self, t_ns: int, *, speed_mps: float, pose_x_m: float) -> Fix | None:
        """Add one odometry sample; return its fix, or None when it was rejected (counted)."""
        if not (math.isfinite(speed_mps) and math.isfinite(pose_x_m)):
            self.rejected += 1
            return None
        if self.fixes and t_ns <= self.fixes[-1].t_ns:
            self.rejected += 1
            return None
        st = self.settings
        v = abs(speed_mps)
        if st.source == 'pose_x':
            s = pose_x_m
        else:
            if self.fixes:
                last = self.fixes[-1]
                self._s += 0.5 * (v + last.speed_mps) * (t_ns - last.t_ns) * 1e-9
            s = self._s
        fix = Fix(t_ns, st.start_chainage_m + st.direction * s, v)
        self.fixes.append(fix)
        horizon = t_ns - int(st.history_s * 1e9)
        while len(self.fixes) > 2 and self.fixes[1].t_ns < horizon:
            self.fixes.popleft()
        return fix

    def chainage_at(self, t_ns: int) -> float | None:
        """Chainage at ``t_ns`` from the last fix at or before it, moved on by its speed.

        Only fixes stamped at or before ``t_ns`` are used, so the answer does not depend on
        whether later fixes have arrived yet (live and replay agree).
        """
        fix = self._last_before(t_ns)
        if fix is None:
            return None
        return fix.chainage_m + self.settings.direction * fix.speed_mps * (t_ns - fix.t_ns) * 1e-9

    def speed_over(self, t0_ns: int, t1_ns: int) -> tuple[float, float, float] | None:
        """(mean, min, max) speed of the fixes in [t0, t1], else of the last one before t1."""
        inside = [f.speed_mps for f in self.fixes if t0_ns <= f.t_ns <= t1_ns]
        if not inside:
            fix = self._last_before(t1_ns)
            if fix is None:
                return None
            inside = [fix.speed_mps]
        return sum(inside) / len(inside), min(inside), max(inside)

    def _last_before(self, t_ns: int) -> Fix | None:
        best = None
        for f in reversed(self.fixes):
            if f.t_ns <= t_ns:
                best = f
                break
        return best
