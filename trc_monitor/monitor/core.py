"""The comfort monitor as one object: samples in, comfort records and alerts out.

:class:`MonitorCore` is what ``comfort_monitor`` (live), ``trc replay`` (offline) and the fleet
pipeline call. It takes accelerometer samples ``(t_ns, (n, 3) sensor axes)`` and odometry samples
``(t_ns, forward speed, pose x)``, all stamped in integer nanoseconds; it never reads a clock.
Diagnostics take the receiver's clock as an argument.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from trc_monitor.base.errors import InputError
from trc_monitor.base.validate import positive
from trc_monitor.catalog.lines import Line
from trc_monitor.comfort.distance import SegmentAccumulator, TraverseResult, TraverseSettings
from trc_monitor.comfort.resample import UniformResampler, as_stamps
from trc_monitor.comfort.rolling import RollingComfort, WindowResult, WindowSettings
from trc_monitor.monitor.alerts import OK, Alert, AlertEngine, AlertSettings
from trc_monitor.monitor.axes import AxisMap
from trc_monitor.monitor.position import PositionSettings, PositionTracker
from trc_monitor.monitor.predictions import SOURCE_NONE, Lookup, PredictionStore
from trc_monitor.monitor.rawstats import RawStats

STALE = 3


@dataclass(frozen=True, kw_only=True)
class MonitorSettings:
    window: WindowSettings                      # its direction is ignored: both are run
    axes: AxisMap = field(default_factory=AxisMap)
    position: PositionSettings = field(default_factory=PositionSettings)
    alerts: AlertSettings = field(default_factory=AlertSettings)
    imu_timeout_s: float = 0.5
    odom_timeout_s: float = 1.0
    max_traverse_s: float = 600.0

    def __post_init__(self) -> None:
        positive('imu_timeout_s', self.imu_timeout_s)
        positive('odom_timeout_s', self.odom_timeout_s)
        positive('max_traverse_s', self.max_traverse_s)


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
        t, p = self.traverse, self.prediction
        return None if t.wz is None or p is None else t.wz - p.wz

    @property
    def deviation_ratio(self) -> float | None:
        t, p = self.traverse, self.prediction
        return None if t.wz is None or p is None or p.wz <= 0 else t.wz / p.wz - 1.0


@dataclass
class MonitorOutput:
    indices: list[IndexRecord] = field(default_factory=list)
    segments: list[SegmentRecord] = field(default_factory=list)
    alerts: list[Alert] = field(default_factory=list)

    def extend(self, other: MonitorOutput) -> None:
        self.indices += other.indices
        self.segments += other.segments
        self.alerts += other.alerts


@dataclass(frozen=True, kw_only=True)
class DiagnosticReport:
    level: int                       # 0 OK, 1 WARN, 2 ERROR, 3 STALE (diagnostic_msgs)
    message: str
    values: tuple[tuple[str, str], ...]


class MonitorCore:
    def __init__(self, settings: MonitorSettings, line: Line, store: PredictionStore) -> None:
        self.settings, self.line, self.store = settings, line, store
        w = settings.window
        vset = WindowSettings(fs_hz=w.fs_hz, window_s=w.window_s, hop_s=w.hop_s,
                              direction='vertical', detrend=w.detrend, max_gap_s=w.max_gap_s,
                              restart_gap_s=w.restart_gap_s, reorder_s=w.reorder_s)
        self._vres = UniformResampler(vset.grid)
        self._vroll = RollingComfort(vset)
        self._lres: UniformResampler | None = None
        self._lroll: RollingComfort | None = None
        if settings.axes.lateral_enabled:
            lset = WindowSettings(fs_hz=w.fs_hz, window_s=w.window_s, hop_s=w.hop_s,
                                  direction='lateral', detrend=w.detrend, max_gap_s=w.max_gap_s,
                                  restart_gap_s=w.restart_gap_s, reorder_s=w.reorder_s)
            self._lres, self._lroll = UniformResampler(lset.grid), RollingComfort(lset)
        self._segacc = SegmentAccumulator(
            line.intervals(),
            TraverseSettings(fs_hz=w.fs_hz, direction='vertical', detrend=w.detrend,
                             max_traverse_s=settings.max_traverse_s, max_gap_s=w.max_gap_s,
                             restart_gap_s=w.restart_gap_s, reorder_s=w.reorder_s))
        self._pos = PositionTracker(settings.position)
        self._raw = RawStats()
        self.alerts = AlertEngine(settings.alerts, line=line.name)
        self.nonfinite = 0
        self.imu_samples = 0
        self.odom_samples = 0
        self.last_index: IndexRecord | None = None
        self._receipts: dict[str, list[int]] = {'imu': [], 'odom': []}
        self._last_receipt: dict[str, int | None] = {'imu': None, 'odom': None}
        self._started_ns: int | None = None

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
        ok = np.isfinite(a).all(axis=1)
        if not ok.all():
            self.nonfinite += int((~ok).sum())
        vertical, lateral = self.settings.axes.apply(a[ok])
        t_ok = t[ok]
        self.imu_samples += int(t_ok.size)
        self._raw.add(t_ok, vertical, t[~ok])
        chunks = self._vres.push(t_ok, vertical)
        vwin = self._vroll.consume_grid(chunks)
        lwin = (self._lroll.consume_grid(self._lres.push(t_ok, lateral))
                if self._lroll is not None and self._lres is not None and lateral is not None
                else [])
        out = MonitorOutput()
        trav = self._segacc.consume_grid(chunks)
        self._windows(vwin, lwin, out)
        self._traverses(trav, out)
        return out

    def next_due_ns(self) -> int | None:
        """The IMU stamp that completes the next window (None before the first sample)."""
        end = self._vroll.next_window_end_ns()
        if end is None:
            return None
        return end + int(round(self.settings.window.reorder_s * 1e9))

    def push_odometry(self, t_ns: int, *, speed_mps: float, pose_x_m: float) -> MonitorOutput:
        """One odometry sample: forward speed (m/s, twist.linear.x) and pose x (m)."""
        self.odom_samples += 1
        fix = self._pos.push(int(t_ns), speed_mps=speed_mps, pose_x_m=pose_x_m)
        out = MonitorOutput()
        if fix is not None:
            self._traverses(self._segacc.push_position(fix.t_ns, fix.chainage_m), out)
        return out

    def push_odometry_many(self, t_ns: ArrayLike, *, speed_mps: ArrayLike,
                           pose_x_m: ArrayLike) -> MonitorOutput:
        """Several odometry samples at once: the same as :meth:`push_odometry` for each."""
        t = np.atleast_1d(as_stamps(t_ns, 'odom t_ns'))
        v = np.atleast_1d(np.asarray(speed_mps, dtype=np.float64))
        x = np.atleast_1d(np.asarray(pose_x_m, dtype=np.float64))
        if not t.shape == v.shape == x.shape:
            raise InputError(f'odom t_ns {t.shape}, speed_mps {v.shape} and pose_x_m '
                             f'{x.shape} must have one shape')
        self.odom_samples += int(t.size)
        ft, fc, _ = self._pos.push_many(t, v, x)
        out = MonitorOutput()
        if ft.size:
            self._traverses(self._segacc.push_position(ft, fc), out)
        return out

    def finish(self) -> MonitorOutput:
        """End of the stream (replay, or a node shutting down): flush what is held."""
        out = MonitorOutput()
        chunks = self._vres.flush()
        vwin = self._vroll.consume_grid(chunks)
        lwin = (self._lroll.consume_grid(self._lres.flush())
                if self._lroll is not None and self._lres is not None else [])
        trav = self._segacc.consume_grid(chunks) + self._segacc.finish()
        self._windows(vwin, lwin, out)
        self._traverses(trav, out)
        return out

    def _windows(self, vwin: list[WindowResult], lwin: list[WindowResult],
                 out: MonitorOutput) -> None:
        lat = {(w.t_start_ns, w.t_end_ns): w for w in lwin}
        for w in vwin:
            chain = self._pos.chainage_at(w.t_end_ns)
            seg = self.line.segment_at(chain) if chain is not None else None
            sp = self._pos.speed_over(w.t_start_ns, w.t_end_ns)
            seg_id = seg.segment_id if seg is not None else ''
            pred = self.store.lookup(seg_id, None if sp is None else sp[0])
            rec = IndexRecord(t_start_ns=w.t_start_ns, t_end_ns=w.t_end_ns, vertical=w,
                              lateral=lat.get((w.t_start_ns, w.t_end_ns)),
                              speed_mps=None if sp is None else sp[0], chainage_m=chain,
                              segment_id=seg_id, prediction=pred)
            out.indices.append(rec)
            self.last_index = rec
            out.alerts += self.alerts.window(t_ns=w.t_end_ns, wz=w.wz,
                                             gap=w.reason == 'gap', segment_id=seg_id,
                                             fault=self._fault(w))

    def _fault(self, w: WindowResult) -> str:
        n, mean, std, bad = self._raw.window(w.t_start_ns, w.t_end_ns)
        s = self.settings.alerts
        if bad:
            return f'{bad} non-finite samples in the window (dropped)'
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
            seg = next(s for s in self.line.segments if s.segment_id == t.segment_id)
            sp = self._pos.speed_over(t.t_start_ns, t.t_end_ns)
            pred = self.store.lookup(t.segment_id, None if sp is None else sp[0])
            rec = SegmentRecord(traverse=t, chainage_start_m=seg.start_m,
                                chainage_end_m=seg.end_m, prediction=pred, speed=sp)
            out.segments.append(rec)
            if t.valid and t.complete and t.wz is not None and pred is not None and pred.wz > 0:
                out.alerts += self.alerts.traverse(t_ns=t.t_end_ns, segment_id=t.segment_id,
                                                   wz_measured=t.wz, wz_predicted=pred.wz)

    def counters(self) -> dict[str, int]:
        """What was counted instead of used: the sample and message tallies."""
        c = self._vres.counters
        return {'imu_samples': self.imu_samples, 'odom_samples': self.odom_samples,
                'late_samples': c.late, 'duplicate_samples': c.duplicate,
                'grid_restarts': c.restarts, 'nonfinite_samples': self.nonfinite,
                'samples_without_position': self._segacc.no_position,
                'rejected_odometry': self._pos.rejected}

    # -- diagnostics (the receiver's clock comes in as now_ns) ---------------------------------
    def note_receipt(self, kind: str, now_ns: int, count: int = 1) -> None:
        """Record that ``count`` messages of ``kind`` ('imu' or 'odom') arrived at ``now_ns``."""
        if self._started_ns is None:
            self._started_ns = now_ns
        self._receipts[kind].extend([now_ns] * count)
        self._last_receipt[kind] = now_ns

    def diagnostics(self, now_ns: int, *, period_s: float = 1.0) -> DiagnosticReport:
        """Level and key values for ``/diagnostics``; rates over the last ``period_s``."""
        s = self.settings
        rates = {}
        for kind, stamps in self._receipts.items():
            cut = now_ns - int(period_s * 1e9)
            kept = [x for x in stamps if x > cut]
            self._receipts[kind] = kept
            rates[kind] = len(kept) / period_s
        stale = []
        for kind, timeout in (('imu', s.imu_timeout_s), ('odom', s.odom_timeout_s)):
            last = self._last_receipt[kind]
            since = self._started_ns if last is None else last
            if since is None or (now_ns - since) * 1e-9 > timeout:
                stale.append(kind)
        level = self.alerts.worst_level
        if stale:
            level, msg = STALE, 'no ' + ' and no '.join(
                {'imu': 'IMU', 'odom': 'odometry'}[k] for k in stale) + ' within the timeout'
        elif level == OK:
            msg = 'comfort within limits'
        else:
            msg = '; '.join(a.text for a in self.alerts.active.values())
        li = self.last_index
        wz = li.vertical.wz if li is not None else None
        values = (
            ('imu_rate_hz', f'{rates["imu"]:.1f}'), ('odom_rate_hz', f'{rates["odom"]:.1f}'),
            ('wz_vertical', 'n/a' if wz is None else f'{wz:.3f}'),
            ('segment_id', li.segment_id if li is not None else ''),
        ) + tuple((k, str(v)) for k, v in self.counters().items()) + (
            ('active_alerts', str(len(self.alerts.active))),
        )
        return DiagnosticReport(level=level, message=msg, values=values)


def prediction_fields(p: Lookup | None) -> tuple[float, int, str, bool]:
    """(wz, source, version, extrapolated) with NaN / SOURCE_NONE when there is no prediction."""
    if p is None:
        return math.nan, SOURCE_NONE, '', False
    return p.wz, p.source, p.version, p.extrapolated
