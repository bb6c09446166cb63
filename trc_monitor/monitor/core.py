"""The comfort monitor as one object: samples in, comfort records and alerts out.

:class:`MonitorCore` is what ``comfort_monitor`` (live), ``trc replay`` (offline) and the fleet
pipeline call. It takes accelerometer samples ``(t_ns, (n, 3) sensor axes)`` and odometry samples
``(t_ns, forward speed, pose x)``, all stamped in integer nanoseconds; it never reads a clock.
Diagnostics take the receiver's clock as an argument.
"""
from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike

from trc_monitor.base.enums import DiagnosticLevel
from trc_monitor.base.errors import InputError
from trc_monitor.base.validate import positive
from trc_monitor.catalog.lines import Line, Segment
from trc_monitor.comfort.distance import SegmentAccumulator, TraverseResult, TraverseSettings
from trc_monitor.comfort.en12299 import BLOCK_S, ComfortBlock, En12299Stream
from trc_monitor.comfort.filters import MIN_FS_HZ, push_jobs
from trc_monitor.comfort.frozen import maker
from trc_monitor.comfort.iso2631 import Iso2631Result, Iso2631Stream
from trc_monitor.comfort.resample import (
    GridChunk,
    UniformResampler,
    as_stamps,
    grid_time_ns,
    row_chunk,
)
from trc_monitor.comfort.rolling import (
    RollingComfort,
    WindowResult,
    WindowSettings,
    consume_together,
)
from trc_monitor.monitor.alerts import Alert, AlertEngine, AlertSettings
from trc_monitor.monitor.axes import AxisMap
from trc_monitor.monitor.outputs import bounded
from trc_monitor.monitor.position import PositionSettings, PositionTracker
from trc_monitor.monitor.predictions import SOURCE_NAMES, SOURCE_NONE, Lookup, PredictionStore
from trc_monitor.monitor.rawstats import RawStats
from trc_monitor.monitor.stamps import imu_guard, odom_guard

#: an input silent beyond its timeout (``diagnostic_msgs/DiagnosticStatus.STALE``)
STALE = DiagnosticLevel.STALE
OK, WARN = DiagnosticLevel.OK, DiagnosticLevel.WARN
STANDARD_GRAVITY = 9.80665
#: default accelerometer range: +-16 g, the largest full scale of common MEMS IMUs
ACCEL_LIMIT_MPS2 = 16 * STANDARD_GRAVITY
#: the largest accel_limit_mps2 accepted: +-200 g (shock accelerometers)
ACCEL_LIMIT_MAX_MPS2 = 200 * STANDARD_GRAVITY
#: default odometry speed range: 100 m/s (360 km/h, above every metro and most high-speed trains)
SPEED_LIMIT_MPS = 100.0
SPEED_LIMIT_MAX_MPS = 200.0
#: |pose x| beyond 10 000 km is not a position on a line
POSE_LIMIT_M = 1e7
_INT_MIN = int(np.iinfo(np.int64).min)


@dataclass(frozen=True, kw_only=True)
class MonitorSettings:
    """The core's settings, composed of the window, axes, position and alert settings.

    Besides those: the input timeouts [s], the longest traverse [s] and the accepted input
    ranges.
    """

    window: WindowSettings                      # its direction is ignored: both are run
    axes: AxisMap = field(default_factory=AxisMap)
    position: PositionSettings = field(default_factory=PositionSettings)
    alerts: AlertSettings = field(default_factory=AlertSettings)
    imu_timeout_s: float = 0.5
    odom_timeout_s: float = 1.0
    max_traverse_s: float = 600.0
    accel_limit_mps2: float = ACCEL_LIMIT_MPS2
    speed_limit_mps: float = SPEED_LIMIT_MPS

    def __post_init__(self) -> None:
        positive('imu_timeout_s', self.imu_timeout_s)
        positive('odom_timeout_s', self.odom_timeout_s)
        positive('max_traverse_s', self.max_traverse_s)
        if positive('accel_limit_mps2', self.accel_limit_mps2) > ACCEL_LIMIT_MAX_MPS2:
            raise InputError(f'accel_limit_mps2={self.accel_limit_mps2!r} must be <= '
                             f'{ACCEL_LIMIT_MAX_MPS2:g} (200 g)')
        if positive('speed_limit_mps', self.speed_limit_mps) > SPEED_LIMIT_MAX_MPS:
            raise InputError(f'speed_limit_mps={self.speed_limit_mps!r} must be <= '
                             f'{SPEED_LIMIT_MAX_MPS:g}')


@dataclass(frozen=True, kw_only=True)
class IndexRecord:
    """One rolling window (the content of a ComfortIndex message)."""

    t_start_ns: int
    t_end_ns: int
    vertical: WindowResult
    lateral: WindowResult | None
    speed_mps: float | None
    chainage_m: float | None
    segment_id: str
    prediction: Lookup | None


_index_record = maker(IndexRecord)

NO_LATERAL = 'no lateral axis'
"""Why a closing block has no N_MV without a lateral axis (the x and y terms are missing)."""


@dataclass(frozen=True, kw_only=True)
class BlockRecord:
    """One EN 12299 5 s block of the grid (C_c per axis; N_MV, N_VD every 5 min).

    The block that closes a 5 min period has ``block.period_end``; its N_MV and N_VD are None
    with ``block.period_reason`` 'gap' when a block of the period is invalid, or
    :data:`NO_LATERAL` without a lateral axis."""

    block: ComfortBlock
    lateral: bool
    """False without a lateral axis: only C_cz is measured (C_cx, C_cy, N_MV, N_VD are not)."""
    filled_samples: int
    """Grid samples of the block interpolated across a hole longer than ``max_gap_s`` (a gap,
    as for the rolling W_z); > 0 makes the block invalid."""

    @property
    def valid(self) -> bool:
        """Whether the block is whole (no sample of it was filled across a gap)."""
        return self.filled_samples == 0


@dataclass(frozen=True, kw_only=True)
class SegmentRecord:
    """One traverse of a segment (the content of a SegmentComfort message)."""

    traverse: TraverseResult
    chainage_start_m: float
    chainage_end_m: float
    prediction: Lookup | None
    speed: tuple[float, float, float] | None    # mean, min, max in m/s

    @property
    def deviation(self) -> float | None:
        """Measured minus predicted W_z, or None without both."""
        t, p = self.traverse, self.prediction
        return None if t.wz is None or p is None else t.wz - p.wz

    @property
    def deviation_ratio(self) -> float | None:
        """Measured / predicted W_z - 1, or None without both (or a zero prediction)."""
        t, p = self.traverse, self.prediction
        return None if t.wz is None or p is None or p.wz <= 0 else t.wz / p.wz - 1.0


_segment_record = maker(SegmentRecord)


@dataclass
class MonitorOutput:
    """What one core call produced: windows, traverses and alerts, in stream order."""

    indices: list[IndexRecord] = field(default_factory=list)
    segments: list[SegmentRecord] = field(default_factory=list)
    alerts: list[Alert] = field(default_factory=list)
    blocks: list[BlockRecord] = field(default_factory=list)

    def extend(self, other: MonitorOutput) -> None:
        """Append ``other``'s records to these."""
        self.indices += other.indices
        self.segments += other.segments
        self.alerts += other.alerts
        self.blocks += other.blocks


@dataclass(frozen=True, kw_only=True)
class DiagnosticReport:
    """One ``/diagnostics`` status of one concern.

    The concern (:data:`DIAGNOSTIC_TASKS`), its level, a message and key/value pairs.
    """

    task: str                        # the concern: one of DIAGNOSTIC_TASKS
    level: DiagnosticLevel           # OK, WARN, ERROR, STALE (diagnostic_msgs)
    message: str
    values: tuple[tuple[str, str], ...]


DIAGNOSTIC_TASKS = ('imu input', 'odometry', 'comfort', 'prediction source')
#: counters of each input and how the diagnostics name an increase
_IMU_EVENTS = (('outlier_stamps', 'outlier stamps dropped'),
               ('out_of_range_samples', 'samples beyond accel_limit_mps2 dropped'),
               ('nonfinite_samples', 'non-finite samples dropped'),
               ('late_samples', 'late samples dropped'),
               ('duplicate_samples', 'repeated stamps dropped'),
               ('stream_holes', 'holes of lost samples followed'),
               ('clock_jumps_forward', 'clock jumps forward followed'),
               ('clock_jumps_back', 'clock jumps back followed (new stream)'),
               ('grid_restarts', 'grid restarts after a silence'),
               ('bad_imu_messages', 'undecodable Imu messages dropped'),
               ('imu_frame_changes', 'changes of the Imu frame_id (two sensors on the topic?)'),
               ('bursts', 'bursts above twice the grid rate'))
_ODOM_EVENTS = (('odometry_outlier_stamps', 'outlier stamps dropped'),
                ('out_of_range_odometry', 'samples beyond speed_limit_mps or POSE_LIMIT_M '
                 'dropped'),
                ('nonfinite_odometry', 'non-finite samples dropped'),
                ('rejected_odometry', 'samples out of order or repeated dropped'),
                ('odometry_clock_jumps', 'clock jumps followed'),
                ('bad_odometry_messages', 'undecodable Odometry messages dropped'),
                ('samples_without_position', 'IMU samples left without a position'))


class MonitorCore:
    """The comfort monitor without ROS: samples in, windows, traverses and alerts out.

    Parameters
    ----------
    settings : MonitorSettings
        Window, axes, position, alert settings and timeouts.
    line : Line
        The line whose segments the traverses are cut on.
    store : PredictionStore
        Where predictions come from (paper model, refit, table, messages or none).

    Notes
    -----
    Time comes in only as integer nanoseconds in the samples (and as ``now_ns`` for the
    diagnostics): no clock is read, so live, replay and fleet give the same numbers for the same
    data. Each push returns a :class:`MonitorOutput`; :meth:`finish` flushes what the stream
    still holds. Bad samples (non-finite, out of range, late, outlier stamps) are dropped and
    counted (:meth:`counters`), never passed on.
    """

    def __init__(self, settings: MonitorSettings, line: Line, store: PredictionStore) -> None:
        self.settings, self.line, self.store = settings, line, store
        self._base = {'late': 0, 'duplicate': 0, 'restarts': 0, 'no_position': 0}
        fs = settings.window.fs_hz
        on = fs >= MIN_FS_HZ and _whole_block(fs)
        # ISO 2631-1 over the whole run (kept across stream restarts): Wk vertical, Wd lateral
        self._iso_v = Iso2631Stream(fs, curve='Wk') if on else None
        self._iso_l = (Iso2631Stream(fs, curve='Wd')
                       if on and settings.axes.lateral_enabled else None)
        self._new_stream()
        self._pos = PositionTracker(settings.position, hold_limit_s=settings.max_traverse_s)
        # a window's span with a period to spare: the fixes its look-ups take
        self._window_ns = int(round((settings.window.window_s + 1.0 / fs) * 1e9))
        self._period_ns = 1e9 / settings.window.fs_hz
        self._seg_sorted = sorted(line.segments, key=lambda g: g.start_m)
        self._seg_starts = [g.start_m for g in self._seg_sorted]
        self._seg_by_id = {g.segment_id: g for g in reversed(line.segments)}
        self._rejected_base = 0
        w = settings.window
        self._imu_guard = imu_guard(w.fs_hz, w.grid.reorder_s, w.grid.max_gap_s)
        self._odom_guard = odom_guard(settings.odom_timeout_s)
        self.alerts = AlertEngine(settings.alerts, line=line.name)
        self.nonfinite = 0
        self.out_of_range = 0
        self.odom_out_of_range = 0
        self.odom_nonfinite = 0
        self.bursts = 0
        self.imu_samples = 0
        self.odom_samples = 0
        self.last_index: IndexRecord | None = None
        self._receipts: dict[str, list[int]] = {'imu': [], 'odom': []}
        self._last_receipt: dict[str, int | None] = {'imu': None, 'odom': None}
        self._started_ns: int | None = None
        self._diag_prev: dict[str, int] = {}

    def apply_dynamic_settings(self, settings: MonitorSettings) -> None:
        """Take new settings at run time (the node's dynamic parameters).

        Parameters
        ----------
        settings : MonitorSettings
            The new settings. The alert rules take the new limits from the next window on (their
            debounce state is kept); the timeouts count from the next diagnostics report. Window,
            grid and position settings are read-only parameters, fixed when the core was made.
        """
        self.settings = settings
        self.alerts.s = settings.alerts

    def _new_stream(self) -> None:
        """The IMU pipeline from nothing: at start and after a backward clock jump."""
        w = self.settings.window
        vset = replace(w, direction='vertical')
        # one resampler for every axis (rows: vertical, then lateral and longitudinal): the
        # axes share their stamps, so their grids coincide
        self._res = UniformResampler(vset.grid)
        self._vroll = RollingComfort(vset)
        self._lroll: RollingComfort | None = None
        self._lateral = self.settings.axes.lateral_enabled
        if self._lateral:
            self._lroll = RollingComfort(replace(w, direction='lateral'))
        self._en = (En12299Stream(w.fs_hz)
                    if w.fs_hz >= MIN_FS_HZ and _whole_block(w.fs_hz) else None)
        self._en_piece = -1
        self._segacc = SegmentAccumulator(
            self.line.intervals(),
            TraverseSettings(grid=w.grid, direction='vertical', detrend=w.detrend,
                             max_traverse_s=self.settings.max_traverse_s))
        self._raw = RawStats()

    def _restart_stream(self, out: MonitorOutput) -> None:
        """A backward clock jump was confirmed: close the old stream, start a new one."""
        out.extend(self._finish_stream())
        c = self._res.counters
        self._base['late'] += c.late
        self._base['duplicate'] += c.duplicate
        self._base['restarts'] += c.restarts + 1
        self._base['no_position'] += self._segacc.no_position
        self._new_stream()

    # -- data ---------------------------------------------------------------------------------
    def push_imu(self, t_ns: ArrayLike, accel_mps2: ArrayLike) -> MonitorOutput:
        """Accelerometer samples: stamps (n,) and sensor-axis accelerations (n, 3) in m/s^2.

        Samples with a non-finite component are dropped, counted in ``nonfinite`` and reported
        by the sensor-fault rule; the others go on.
        """
        t = np.atleast_1d(as_stamps(t_ns, 'imu t_ns'))
        a = np.asarray(accel_mps2, dtype=np.float64).reshape(-1, 3)
        if a.shape[0] != t.size:
            raise InputError(f'imu t_ns has {t.size} stamps but accel_mps2 {a.shape[0]} rows')
        limit = self.settings.accel_limit_mps2
        # the usual case: all finite and in range (a NaN max or min fails the test)
        if a.size and bool(a.max() <= limit) and bool(-a.min() <= limit):
            n_finite = good = t.size
        else:
            mag = np.abs(a)
            fin = np.isfinite(a)
            finite = fin[:, 0] & fin[:, 1] & fin[:, 2]
            mag = np.where(fin, mag, 0.0) <= limit
            ok = finite & mag[:, 0] & mag[:, 1] & mag[:, 2]
            n_finite, good = int(np.count_nonzero(finite)), int(np.count_nonzero(ok))
        self.nonfinite += t.size - n_finite
        self.out_of_range += n_finite - good
        out = MonitorOutput()
        if good < t.size:
            self._raw.add(np.empty(0, np.int64), np.empty(0), t[~ok])
            t, a = t[ok], a[ok]
        self.imu_samples += good
        for tr, ar, back in self._imu_guard.push(t, a):
            if back:
                self._restart_stream(out)
            self._imu_run(tr, ar, out)
        return out

    def _imu_run(self, t_ok: np.ndarray, a: np.ndarray, out: MonitorOutput) -> None:
        """Accepted samples (in range, stamps checked) into the pipeline."""
        rows = self.settings.axes.rows(a)      # vertical (gravity removed), lateral, longitudinal
        self._raw.add(t_ok, rows[0], np.empty(0, np.int64))
        self._grid(self._res.push_rows(t_ok, rows), out)

    def _grid(self, grid: list[GridChunk], out: MonitorOutput) -> None:
        """Grid chunks of every axis (rows) into the windows, blocks and traverses."""
        chunks = [row_chunk(c, 0) for c in grid]
        if self._lroll is not None:        # one rFFT call for the windows of both
            vwin, lwin = consume_together([self._vroll, self._lroll],
                                          [chunks, [row_chunk(c, 1) for c in grid]])
        else:
            vwin, lwin = self._vroll.consume_grid(chunks), []
        trav = self._segacc.consume_grid(chunks)
        first = len(out.alerts)
        self._windows(vwin, lwin, out)
        self._blocks(grid, out)
        self._traverses(trav, out)
        if len(out.alerts) - first > 1:
            # the alerts of windows and traverses decided in one call, in stamp order: the
            # order in which the node, fed message by message, decides them (a traverse whose
            # last fix came before the IMU closes in an odometry call of its own)
            out.alerts[first:] = sorted(out.alerts[first:], key=lambda a: a.t_ns)

    def next_due_ns(self) -> int | None:
        """The IMU stamp that completes the next window (None before the first sample)."""
        end = self._vroll.next_window_end_ns()
        if end is None:
            return None
        return end + int(round(self.settings.window.grid.reorder_s * 1e9))

    def imu_stamps(self) -> tuple[int, int | None, int]:
        """The IMU stamp guard's state: samples held, the newest accepted stamp and its
        tolerance [ns] (a sample farther than that from the newest opens a candidate)."""
        g = self._imu_guard
        return g.holding, g.newest_ns, g.tolerance_ns

    def push_odometry(self, t_ns: int, *, speed_mps: float, pose_x_m: float) -> MonitorOutput:
        """One odometry sample: forward speed (m/s, twist.linear.x) and pose x (m)."""
        return self.push_odometry_many(np.array([int(t_ns)], np.int64), speed_mps=[speed_mps],
                                       pose_x_m=[pose_x_m])

    def push_odometry_many(self, t_ns: ArrayLike, *, speed_mps: ArrayLike,
                           pose_x_m: ArrayLike) -> MonitorOutput:
        """Several odometry samples at once: the same as :meth:`push_odometry` for each.

        A sample with a non-finite value, |speed| > ``speed_limit_mps`` or |pose x| >
        ``POSE_LIMIT_M`` is dropped and counted; stamps go through the outlier rule.
        """
        t = np.atleast_1d(as_stamps(t_ns, 'odom t_ns'))
        v = np.atleast_1d(np.asarray(speed_mps, dtype=np.float64))
        x = np.atleast_1d(np.asarray(pose_x_m, dtype=np.float64))
        if not t.shape == v.shape == x.shape:
            raise InputError(f'odom t_ns {t.shape}, speed_mps {v.shape} and pose_x_m '
                             f'{x.shape} must have one shape')
        self.odom_samples += int(t.size)
        out = MonitorOutput()
        if not t.size:
            return out
        limit = self.settings.speed_limit_mps
        vx = np.stack((v, x), axis=1)
        # the usual case: every value finite and in range (a NaN fails both tests)
        if (v.max() <= limit and -v.min() <= limit and x.max() <= POSE_LIMIT_M
                and -x.min() <= POSE_LIMIT_M):
            tok, vxok = t, vx
        else:
            finite = np.isfinite(v) & np.isfinite(x)
            ok = finite & (np.abs(np.where(finite, v, 0.0)) <= limit) & (
                np.abs(np.where(finite, x, 0.0)) <= POSE_LIMIT_M)
            self.odom_nonfinite += int(np.count_nonzero(~finite))
            self.odom_out_of_range += int(np.count_nonzero(finite & ~ok))
            tok, vxok = t[ok], vx[ok]
        for tr, vx, back in self._odom_guard.push(tok, vxok):
            if back:
                self._rejected_base += self._pos.rejected
                self._pos = PositionTracker(self.settings.position,
                                            hold_limit_s=self.settings.max_traverse_s)
            self._pos.hold_from_ns = self._hold_from()
            f = self._pos.push_fixes(tr, vx[:, 0], vx[:, 1])
            if f.t_ns.size:
                self._traverses(self._segacc.push_position(f.place_t_ns, f.place_chainage_m),
                                out)
        return out

    def _hold_from(self) -> int:
        """The oldest stamp whose fixes a result still to come may take.

        The open traverse's start (its speed is taken over its fixes when it closes), the
        oldest sample waiting for a fix (a traverse may start there) and the next window's
        start; before the first IMU sample, every fix. The tracker keeps the fixes from there
        on, up to ``max_traverse_s`` back, however far the odometry runs ahead of the IMU, so
        the answers do not depend on when the fixes came (a replay and the node agree).
        """
        end = self._vroll.next_window_end_ns()
        if end is None:
            return _INT_MIN
        starts = [end - self._window_ns]
        for t in (self._segacc.open_since_ns, self._segacc.waiting_since_ns):
            if t is not None:
                starts.append(t)
        return min(starts)

    def finish(self) -> MonitorOutput:
        """End of the stream (replay, or a node shutting down): flush what is held."""
        out = MonitorOutput()
        for tr, vx, back in self._odom_guard.flush():
            if not back:
                self._pos.hold_from_ns = self._hold_from()
                f = self._pos.push_fixes(tr, vx[:, 0], vx[:, 1])
                if f.t_ns.size:
                    self._traverses(self._segacc.push_position(f.place_t_ns,
                                                               f.place_chainage_m), out)
        for tr, ar, back in self._imu_guard.flush():
            if back:
                self._restart_stream(out)
            self._imu_run(tr, ar, out)
        out.extend(self._finish_stream())
        return out

    def _finish_stream(self) -> MonitorOutput:
        out = MonitorOutput()
        self._grid(self._res.flush_rows(), out)
        self._traverses(self._segacc.finish(), out)
        return out

    def _blocks(self, grid: list[GridChunk], out: MonitorOutput) -> None:
        """The grid chunks (rows: vertical, lateral, longitudinal) into the EN 12299 blocks.

        The axes share one resampler, so their chunks coincide; a new grid piece (a restart
        after a silence) restarts the filters and the 5 min period. Each filter runs once: the
        vertical Wb (EN 12299) and Wk (ISO 2631-1) filter the same row, and the lateral Wd
        serves both standards (the same curve, start and samples). The four filters of a chunk
        run in one call (:func:`~trc_monitor.comfort.filters.push_jobs`: their transforms
        batched, each filter's numbers those of its own ``push_rows``). Without a lateral axis
        x and y are zeros (one zero row feeds both Wd filters).
        """
        en = self._en
        if en is None:
            return
        lateral = self._lateral
        period_ns = self._period_ns
        for c in grid:
            if c.piece != self._en_piece:
                en.reset()
                for iso in (self._iso_v, self._iso_l):
                    if iso is not None:
                        iso.restart()
                self._en_piece = c.piece
            m = c.gap.size
            if lateral:
                rows, rx, ry = c.values, 2, 1
            else:
                rows, rx, ry = np.zeros((2, m)), 1, 1
                rows[0] = c.values[0]
            fx, fy, fz = en.filters
            w = np.empty((3, m))
            jobs = [(fx, rx), (fy, ry), (fz, 0)]
            dest = [w[0:1], w[1:2], w[2:3]]
            if self._iso_v is not None:
                jobs.append((self._iso_v.filter, 0))
                dest.append(np.empty((1, m)))
            got = push_jobs(jobs, rows, dest)
            if self._iso_v is not None:
                self._iso_v.push_weighted(got[3][0])
            done = en.push_weighted(grid_time_ns(c.origin_ns, c.k0, period_ns), w, c.gap)
            if self._iso_l is not None and lateral:
                self._iso_l.push_weighted(w[1])
            for blk in done:
                if not lateral:
                    blk = replace(blk, nmv=None, nmv_class=None, nvd=None,
                                  period_reason=NO_LATERAL if blk.period_end else None)
                out.blocks.append(BlockRecord(block=blk, lateral=lateral,
                                              filled_samples=blk.filled_samples))

    def iso2631(self) -> dict[str, Iso2631Result | None]:
        """The ISO 2631-1 evaluation of the run so far: vertical (Wk), lateral (Wd) or None."""
        return {d: None if s is None else s.result()
                for d, s in (('vertical', self._iso_v), ('lateral', self._iso_l))}

    def _windows(self, vwin: list[WindowResult], lwin: list[WindowResult],
                 out: MonitorOutput) -> None:
        if not vwin:
            return
        lat = {(w.t_start_ns, w.t_end_ns): w for w in lwin}
        t0 = [w.t_start_ns for w in vwin]
        t1 = [w.t_end_ns for w in vwin]
        # the position look-ups and the raw statistics of every window at once (the state
        # they read does not change within this call)
        chains, speeds = self._pos.windows(t0, t1)
        raws = self._raw.windows(t0, t1)
        lookup, segment_at, alerts = self.store.lookup, self._segment_at, self.alerts
        for w, chain, sp, raw in zip(vwin, chains, speeds, raws):
            seg = segment_at(chain) if chain is not None else None
            seg_id = seg.segment_id if seg is not None else ''
            speed = None if sp is None else sp[0]
            rec = _index_record(t_start_ns=w.t_start_ns, t_end_ns=w.t_end_ns, vertical=w,
                                lateral=lat.get((w.t_start_ns, w.t_end_ns)),
                                speed_mps=speed, chainage_m=chain,
                                segment_id=seg_id, prediction=lookup(seg_id, speed))
            out.indices.append(rec)
            self.last_index = rec
            found = alerts.window(t_ns=w.t_end_ns, wz=w.wz, gap=w.reason == 'gap',
                                  segment_id=seg_id, fault=self._fault_of(*raw))
            if found:
                out.alerts += found

    def _segment_at(self, chainage_m: float) -> Segment | None:
        """``self.line.segment_at``: the segments do not overlap (the segment accumulator
        refuses a line whose segments do), so the one segment whose start is the last at or
        before the chainage is the only candidate."""
        i = bisect_right(self._seg_starts, chainage_m) - 1
        if i < 0:
            return None
        seg = self._seg_sorted[i]
        return seg if seg.start_m <= chainage_m < seg.end_m else None

    def _fault(self, w: WindowResult) -> str:
        return self._fault_of(*self._raw.window(w.t_start_ns, w.t_end_ns))

    def _fault_of(self, n: int, mean: float, std: float, bad: int) -> str:
        s = self.settings.alerts
        if bad:
            return f'{bad} non-finite or out-of-range samples in the window (dropped)'
        if n == 0:
            return ''
        if abs(mean) > s.gravity_tolerance_mps2:
            return (f'vertical mean {mean:+.2f} m/s^2 after removing gravity exceeds '
                    f'{s.gravity_tolerance_mps2:g}: check vertical_axis and the mounting')
        if std < s.flatline_std_mps2:
            return f'vertical standard deviation {std:.2g} m/s^2: the sensor looks stuck'
        return ''

    def _traverses(self, trav: list[TraverseResult], out: MonitorOutput) -> None:
        for t in trav:
            seg = self._seg_by_id[t.segment_id]
            sp = self._pos.speed_over(t.t_start_ns, t.t_end_ns)
            pred = self.store.lookup(t.segment_id, None if sp is None else sp[0])
            rec = _segment_record(traverse=t, chainage_start_m=seg.start_m,
                                  chainage_end_m=seg.end_m, prediction=pred, speed=sp)
            out.segments.append(rec)
            if t.valid and t.complete and t.wz is not None and pred is not None and pred.wz > 0:
                out.alerts += self.alerts.traverse(t_ns=t.t_end_ns, segment_id=t.segment_id,
                                                   wz_measured=t.wz, wz_predicted=pred.wz,
                                                   spread=pred.spread)

    def counters(self) -> dict[str, int]:
        """What was counted instead of used: the sample and message tallies."""
        c, b, ig, og = self._res.counters, self._base, self._imu_guard, self._odom_guard
        return {'imu_samples': self.imu_samples, 'odom_samples': self.odom_samples,
                'late_samples': b['late'] + c.late,
                'duplicate_samples': b['duplicate'] + c.duplicate,
                'grid_restarts': b['restarts'] + c.restarts, 'nonfinite_samples': self.nonfinite,
                'out_of_range_samples': self.out_of_range, 'outlier_stamps': ig.outliers,
                'stream_holes': ig.holes, 'clock_jumps_forward': ig.jumps_forward,
                'clock_jumps_back': ig.jumps_back,
                'samples_without_position': b['no_position'] + self._segacc.no_position,
                'rejected_odometry': self._rejected_base + self._pos.rejected,
                'nonfinite_odometry': self.odom_nonfinite,
                'out_of_range_odometry': self.odom_out_of_range,
                'odometry_outlier_stamps': og.outliers,
                'odometry_clock_jumps': og.jumps_forward + og.jumps_back}

    # -- diagnostics (the receiver's clock comes in as now_ns) ---------------------------------
    def note_receipt(self, kind: str, now_ns: int, count: int = 1) -> None:
        """Record that ``count`` messages of ``kind`` ('imu' or 'odom') arrived at ``now_ns``."""
        if self._started_ns is None:
            self._started_ns = now_ns
        self._receipts[kind].extend([now_ns] * count)
        self._last_receipt[kind] = now_ns

    def diagnostics(self, now_ns: int, *, period_s: float = 1.0,
                    bad_imu_messages: int = 0,
                    bad_odometry_messages: int = 0,
                    imu_frame_changes: int = 0) -> list[DiagnosticReport]:
        """One report per concern (:data:`DIAGNOSTIC_TASKS`); rates over the last ``period_s``.

        A counter that grew since the previous call makes its concern WARN for that report and
        is named in the message (the node's own counters come in as arguments: undecodable
        messages, changes of the Imu frame_id); the values carry the running totals. Silence beyond
        ``imu_timeout_s`` / ``odom_timeout_s`` makes the input STALE.
        """
        s = self.settings
        rates = {}
        for kind, stamps in self._receipts.items():
            cut = now_ns - int(period_s * 1e9)
            kept = [x for x in stamps if x > cut]
            self._receipts[kind] = kept
            rates[kind] = len(kept) / period_s
        if rates['imu'] > 2.0 * s.window.fs_hz:
            self.bursts += 1
        c = self.counters()
        c.update(bad_imu_messages=bad_imu_messages, bad_odometry_messages=bad_odometry_messages,
                 imu_frame_changes=imu_frame_changes, bursts=self.bursts)
        prev, self._diag_prev = self._diag_prev, dict(c)
        reports = []
        for task, kind, timeout, events, label in (
                ('imu input', 'imu', s.imu_timeout_s, _IMU_EVENTS, 'IMU'),
                ('odometry', 'odom', s.odom_timeout_s, _ODOM_EVENTS, 'odometry')):
            last = self._last_receipt[kind]
            since = self._started_ns if last is None else last
            grew = [f'{c[k] - prev.get(k, 0)} {text}' for k, text in events
                    if c[k] > prev.get(k, 0)]
            if since is None or (now_ns - since) * 1e-9 > timeout:
                silent = 'never received' if last is None else (
                    f'silent for {(now_ns - last) * 1e-9:.1f} s')
                level, msg = STALE, f'no {label} within the timeout ({timeout:g} s): {silent}'
            elif grew:
                level, msg = WARN, '; '.join(grew) + ' since the last report'
            else:
                level, msg = OK, f'{label} at {rates[kind]:.1f} Hz'
            counted = ('imu_samples',) if kind == 'imu' else ('odom_samples',)
            values = ((f'{kind}_rate_hz', f'{rates[kind]:.1f}'),) + tuple(
                (k, str(c[k])) for k in counted + tuple(k for k, _ in events))
            reports.append(DiagnosticReport(task=task, level=level, message=msg, values=values))
        level = DiagnosticLevel(self.alerts.worst_level)
        li = self.last_index
        if li is None:
            msg = 'no window computed yet'
        elif level == OK:
            msg = 'comfort within limits'
        else:
            msg = '; '.join(a.text for a in self.alerts.active.values())
        wz = li.vertical.wz if li is not None else None
        reports.append(DiagnosticReport(task='comfort', level=level, message=msg, values=(
            ('wz_vertical', 'n/a' if wz is None else bounded(wz)),
            ('window_valid', 'n/a' if li is None else str(li.vertical.valid).lower()),
            ('segment_id', li.segment_id if li is not None else ''),
            ('active_alerts', str(len(self.alerts.active))))))
        p = li.prediction if li is not None else None
        if not self.store.configured:
            level, msg = OK, 'no prediction source configured'
        elif li is None:
            level, msg = OK, 'no window computed yet'
        elif p is None:
            level = WARN if li.segment_id else OK
            msg = (f'no prediction for segment {li.segment_id}' if li.segment_id
                   else 'off the line: no segment to predict')
        else:
            name = SOURCE_NAMES.get(p.source, str(p.source))
            level = WARN if p.extrapolated else OK
            msg = f'{name} {p.version}' + (' (extrapolated beyond its speeds)'
                                           if p.extrapolated else '')
        reports.append(DiagnosticReport(task='prediction source', level=level, message=msg,
                                        values=(
            ('source', '' if p is None else SOURCE_NAMES.get(p.source, str(p.source))),
            ('version', '' if p is None else p.version),
            ('wz_predicted', 'n/a' if p is None else bounded(p.wz)),
            ('extrapolated', 'n/a' if p is None else str(p.extrapolated).lower()))))
        return reports


def _whole_block(fs_hz: float) -> bool:
    """Whether a 5 s block is a whole number of grid samples (else no EN 12299 blocks)."""
    n = round(BLOCK_S * fs_hz)
    return n >= 2 and abs(n - BLOCK_S * fs_hz) <= 1e-6 * n


def prediction_fields(p: Lookup | None) -> tuple[float, int, str, bool]:
    """(wz, source, version, extrapolated) with NaN / SOURCE_NONE when there is no prediction."""
    if p is None:
        return math.nan, SOURCE_NONE, '', False
    return p.wz, p.source, p.version, p.extrapolated
