"""Alert rules with debounce and hysteresis, so one rough joint does not flood the topic.

Defaults and why (docs/monitor.md has the whole argument):

* **Absolute limits** W_z >= 2.5 (WARN: the paper's "moderately comfortable" limit, §2) and
  W_z >= 4.5 (ERROR: "not acceptable" on Sperling's scale). A single impulse is inside every
  window that covers it, that is ``window_s / hop_s`` windows, so a level is raised only after
  ``raise_windows = window_s / hop_s + 1`` consecutive windows reach it: the exceedance has lasted
  longer than one window. It is lowered after as many windows below the limit minus 0.2.
* **Above prediction over a whole segment:** measured / predicted - 1 >= 0.20 (WARN) or >= 0.40
  (ERROR), on complete, valid traverses. The paper's model is within 7.5-16 % of its field tests
  (Table 7), so 20 % is beyond its demonstrated error. A traverse already averages the whole
  segment, so one traverse raises; the alert clears when a traverse is back below the margin
  minus 0.05. Only changes of state are published.
* **Sensor fault:** the gravity-removed vertical mean off zero by more than 2 m/s^2 (a wrong axis
  mapping or a tilted/failed sensor), a standard deviation under 1e-3 m/s^2 (a stuck sensor), or
  non-finite samples (dropped and counted), on 2 consecutive windows.
* **Data loss:** ``data_loss_windows`` (3) consecutive windows invalid for missing samples.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from trc_monitor.base.enums import AlertLevel, AlertReason
from trc_monitor.base.errors import InputError
from trc_monitor.base.validate import at_least, count, positive
from trc_monitor.monitor.outputs import bounded

#: the levels and reasons under their message names (``ComfortAlert.OK``, ``REASON_*``)
OK, WARN, ERROR = AlertLevel.OK, AlertLevel.WARN, AlertLevel.ERROR
REASON_ABSOLUTE_LIMIT = AlertReason.ABSOLUTE_LIMIT
REASON_ABOVE_PREDICTION = AlertReason.ABOVE_PREDICTION
REASON_SENSOR_FAULT = AlertReason.SENSOR_FAULT
REASON_DATA_LOSS = AlertReason.DATA_LOSS
LEVEL_NAMES = {lv: lv.name for lv in AlertLevel}


@dataclass(frozen=True, kw_only=True)
class AlertSettings:
    """Limits, hysteresis and debounce of the alert rules (docs/monitor.md).

    ``wz_*`` are Sperling W_z limits [1], ``deviation_*`` limits on measured / predicted - 1 per
    segment, ``*_windows`` consecutive windows to raise or clear; the sensor checks are in m/s^2.
    """

    wz_warn: float = 2.5
    wz_error: float = 4.5
    wz_hysteresis: float = 0.2
    raise_windows: int = 6
    clear_windows: int = 6
    deviation_warn: float = 0.20
    deviation_error: float = 0.40
    deviation_hysteresis: float = 0.05
    #: against a source with a spread (a fleet baseline): z = ln(measured / predicted) / spread
    deviation_z_warn: float = 3.0
    deviation_z_error: float = 5.0
    deviation_z_hysteresis: float = 0.5
    deviation_min_ratio: float = 0.05
    gravity_tolerance_mps2: float = 2.0
    flatline_std_mps2: float = 1e-3
    fault_windows: int = 2
    data_loss_windows: int = 3

    def __post_init__(self) -> None:
        positive('wz_warn', self.wz_warn)
        if positive('wz_error', self.wz_error) <= self.wz_warn:
            raise InputError(f'wz_error={self.wz_error!r} must be > wz_warn={self.wz_warn!r}')
        at_least('wz_hysteresis', self.wz_hysteresis, 0.0)
        positive('deviation_warn', self.deviation_warn)
        if positive('deviation_error', self.deviation_error) <= self.deviation_warn:
            raise InputError(f'deviation_error={self.deviation_error!r} must be > '
                             f'deviation_warn={self.deviation_warn!r}')
        at_least('deviation_hysteresis', self.deviation_hysteresis, 0.0)
        positive('deviation_z_warn', self.deviation_z_warn)
        if positive('deviation_z_error', self.deviation_z_error) <= self.deviation_z_warn:
            raise InputError(f'deviation_z_error={self.deviation_z_error!r} must be > '
                             f'deviation_z_warn={self.deviation_z_warn!r}')
        at_least('deviation_z_hysteresis', self.deviation_z_hysteresis, 0.0)
        at_least('deviation_min_ratio', self.deviation_min_ratio, 0.0)
        positive('gravity_tolerance_mps2', self.gravity_tolerance_mps2)
        positive('flatline_std_mps2', self.flatline_std_mps2)
        for name in ('raise_windows', 'clear_windows', 'fault_windows', 'data_loss_windows'):
            count(name, getattr(self, name))


@dataclass(frozen=True, kw_only=True)
class Alert:
    """One change of an alert's state (the content of a ComfortAlert message).

    ``value`` is what was compared with ``threshold``; ``active`` is false when it clears.
    """

    t_ns: int
    level: AlertLevel
    reason: AlertReason
    active: bool
    segment_id: str
    text: str
    value: float
    threshold: float
    wz_predicted: float | None = None


class _Debounced:
    """A level that rises after ``n_up`` samples all at or above it, and falls after ``n_down``
    samples all below it (with the hold thresholds of hysteresis)."""

    def __init__(self, n_up: int, n_down: int) -> None:
        self.level = OK
        self._up: deque[AlertLevel] = deque(maxlen=n_up)
        self._down: deque[AlertLevel] = deque(maxlen=n_down)

    def update(self, raw: AlertLevel, hold: AlertLevel) -> AlertLevel | None:
        self._up.append(raw)
        self._down.append(hold)
        level = self.level
        # the newest sample is in each deque: no rise unless it is above the level, no fall
        # unless it is below (the usual case, a steady level, skips both scans)
        if raw > level and len(self._up) == self._up.maxlen and min(self._up) > level:
            self.level = min(self._up)
            return self.level
        if hold < level and len(self._down) == self._down.maxlen and max(self._down) < level:
            self.level = max(self._down)
            return self.level
        return None


def _grade(value: float, warn: float, error: float) -> AlertLevel:
    return ERROR if value >= error else WARN if value >= warn else OK


class AlertEngine:
    """Feeds windows and traverses through the rules; returns the alerts that changed state."""

    def __init__(self, settings: AlertSettings, *, line: str = '') -> None:
        self.s = settings
        self.line = line
        self._abs = _Debounced(settings.raise_windows, settings.clear_windows)
        self._fault = _Debounced(settings.fault_windows, settings.clear_windows)
        self._loss = _Debounced(settings.data_loss_windows, settings.clear_windows)
        self._segments: dict[str, AlertLevel] = {}
        self.active: dict[tuple[AlertReason, str], Alert] = {}

    def _emit(self, a: Alert) -> Alert:
        key = (a.reason, a.segment_id)
        if a.active:
            self.active[key] = a
        else:
            self.active.pop(key, None)
        return a

    def window(self, *, t_ns: int, wz: float | None, gap: bool, segment_id: str,
               fault: str) -> list[Alert]:
        """One rolling window: its W_z (None when invalid), whether it was invalid for a gap,
        and a sensor-fault description ('' when the raw data look sane)."""
        s, out = self.s, []
        if wz is not None:
            raw = _grade(wz, s.wz_warn, s.wz_error)
            hold = _grade(wz, s.wz_warn - s.wz_hysteresis, s.wz_error - s.wz_hysteresis)
            new = self._abs.update(raw, hold)
            if new is not None:
                limit = s.wz_error if new == ERROR else s.wz_warn
                text = (f'W_z {bounded(wz, 2)} has stayed at or above {limit:g} for '
                        f'{s.raise_windows} windows' if new != OK
                        else f'W_z back below the limits ({bounded(wz, 2)})')
                out.append(self._emit(Alert(t_ns=t_ns, level=new, reason=REASON_ABSOLUTE_LIMIT,
                                            active=new != OK, segment_id=segment_id, text=text,
                                            value=wz, threshold=limit if new else s.wz_warn)))
        lost = 1 if gap else 0
        new = self._loss.update(WARN if gap else OK, WARN if gap else OK)
        if new is not None:
            text = (f'{s.data_loss_windows} consecutive windows lost samples' if new
                    else 'accelerometer samples complete again')
            out.append(self._emit(Alert(t_ns=t_ns, level=new, reason=REASON_DATA_LOSS,
                                        active=bool(new), segment_id='', text=text,
                                        value=float(lost), threshold=float(s.data_loss_windows))))
        bad = ERROR if fault else OK
        new = self._fault.update(bad, bad)
        if new is not None:
            text = f'sensor fault: {fault}' if new else 'accelerometer data sane again'
            out.append(self._emit(Alert(t_ns=t_ns, level=new, reason=REASON_SENSOR_FAULT,
                                        active=bool(new), segment_id='', text=text,
                                        value=float(bool(fault)),
                                        threshold=float(s.fault_windows))))
        return out

    def traverse(self, *, t_ns: int, segment_id: str, wz_measured: float,
                 wz_predicted: float, spread: float | None = None) -> list[Alert]:
        """One complete, valid traverse with a prediction.

        Without ``spread`` the rule is in percent: ``measured / predicted - 1`` against
        ``deviation_warn/error``. With ``spread`` (sigma of ln W_z, a fleet baseline's) it is in
        units of the spread: ``z = ln(measured / predicted) / spread`` against
        ``deviation_z_warn/error``, and only while the ratio is also at least
        ``deviation_min_ratio`` above 1 (a segment with a tiny spread does not alert on a
        negligible rise).
        """
        s = self.s
        ratio = wz_measured / wz_predicted - 1.0
        zmode = spread is not None and spread > 0 and wz_measured > 0
        if zmode:
            assert spread is not None
            z = math.log(wz_measured / wz_predicted) / spread
            x = z if ratio >= s.deviation_min_ratio else -math.inf
            warn, err, hyst = s.deviation_z_warn, s.deviation_z_error, s.deviation_z_hysteresis
        else:
            z = x = ratio
            warn, err, hyst = s.deviation_warn, s.deviation_error, s.deviation_hysteresis
        raw = _grade(x, warn, err)
        hold = _grade(x, warn - hyst, err - hyst)
        cur = self._segments.get(segment_id, OK)
        new = raw if raw > cur else hold if hold < cur else cur
        if new == cur:
            return []
        self._segments[segment_id] = new
        limit = err if new == ERROR else warn
        how = (f' ({bounded(z, 1)} spreads)' if zmode else '')
        text = (f'segment {segment_id}: measured W_z {bounded(wz_measured, 2)} is '
                f'{bounded(100 * ratio, 0)} % above the predicted {bounded(wz_predicted, 2)}'
                + how if new else
                f'segment {segment_id}: measured W_z {bounded(wz_measured, 2)} back '
                + (f'within {warn:g} spreads' if zmode else f'within {100 * warn:.0f} %')
                + f' of the predicted {bounded(wz_predicted, 2)}')
        return [self._emit(Alert(t_ns=t_ns, level=new, reason=REASON_ABOVE_PREDICTION,
                                 active=bool(new), segment_id=segment_id, text=text,
                                 value=z if zmode else ratio, threshold=limit,
                                 wz_predicted=wz_predicted))]

    @property
    def worst_level(self) -> AlertLevel:
        """The highest level among the active alerts (``OK`` when none is active)."""
        return max((a.level for a in self.active.values()), default=OK)
