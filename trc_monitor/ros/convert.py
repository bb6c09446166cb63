"""Core records to trc_monitor_msgs messages and back. No logic beyond the field mapping."""
from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from trc_monitor_msgs.msg import ComfortAlert, ComfortIndex, SegmentComfort, SegmentPrediction

from trc_monitor.monitor.alerts import Alert
from trc_monitor.monitor.core import DiagnosticReport, IndexRecord, SegmentRecord
from trc_monitor.monitor.core import prediction_fields as _pred
from trc_monitor.prediction.table import SpeedCurve

NAN = math.nan


def stamp_ns(t: Time) -> int:
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def to_time(t_ns: int) -> Time:
    return Time(sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000))


def _f(v: float | None) -> float:
    return NAN if v is None else float(v)


def index_msg(r: IndexRecord, *, frame_id: str, line: str) -> ComfortIndex:
    m = ComfortIndex()
    m.header.stamp = to_time(r.t_end_ns)
    m.header.frame_id = frame_id
    m.window_start = to_time(r.t_start_ns)
    m.window_s = (r.t_end_ns - r.t_start_ns) * 1e-9
    v = r.vertical
    m.wz_vertical, m.valid_vertical, m.reason_vertical = _f(v.wz), v.valid, v.reason
    m.cc_vertical_mps2 = _f(v.cc_mps2)
    lat = r.lateral
    if lat is None:
        m.wz_lateral, m.valid_lateral, m.reason_lateral, m.cc_lateral_mps2 = (NAN, False,
                                                                             'disabled', NAN)
    else:
        m.wz_lateral, m.valid_lateral, m.reason_lateral = _f(lat.wz), lat.valid, lat.reason
        m.cc_lateral_mps2 = _f(lat.cc_mps2)
    m.speed_mps, m.chainage_m = _f(r.speed_mps), _f(r.chainage_m)
    m.line, m.segment_id = line, r.segment_id
    (m.wz_predicted, m.prediction_source, m.prediction_version,
     m.prediction_extrapolated) = _pred(r.prediction)
    return m


def segment_msg(r: SegmentRecord, *, line: str) -> SegmentComfort:
    t = r.traverse
    m = SegmentComfort()
    m.header.stamp = to_time(t.t_end_ns)
    m.line, m.segment_id = line, t.segment_id
    m.chainage_start_m, m.chainage_end_m = float(r.chainage_start_m), float(r.chainage_end_m)
    m.entry_time, m.exit_time = to_time(t.t_start_ns), to_time(t.t_end_ns)
    m.complete, m.valid, m.reason = bool(t.complete), bool(t.valid), t.reason
    m.wz_measured = _f(t.wz)
    m.wz_predicted, m.prediction_source, m.prediction_version, m.extrapolated = _pred(
        r.prediction)
    m.deviation, m.deviation_ratio = _f(r.deviation), _f(r.deviation_ratio)
    mean, lo, hi = r.speed if r.speed is not None else (NAN, NAN, NAN)
    m.speed_mean_mps, m.speed_min_mps, m.speed_max_mps = float(mean), float(lo), float(hi)
    m.sample_count = int(t.n_samples)
    return m


def alert_msg(a: Alert, *, line: str) -> ComfortAlert:
    m = ComfortAlert()
    m.header.stamp = to_time(a.t_ns)
    m.level, m.reason, m.active = a.level, a.reason, a.active
    m.line, m.segment_id, m.text = line, a.segment_id, a.text
    m.value, m.threshold, m.wz_predicted = float(a.value), float(a.threshold), _f(a.wz_predicted)
    return m


def diagnostics_msg(rep: DiagnosticReport, *, now_ns: int, name: str,
                    hardware_id: str) -> DiagnosticArray:
    arr = DiagnosticArray()
    arr.header.stamp = to_time(now_ns)
    st = DiagnosticStatus()
    st.level = bytes([rep.level])
    st.name, st.message, st.hardware_id = name, rep.message, hardware_id
    st.values = [KeyValue(key=k, value=v) for k, v in rep.values]
    arr.status = [st]
    return arr


def prediction_curve(m: SegmentPrediction) -> SpeedCurve:
    """The speed curve of a SegmentPrediction message (validated: bad ones raise)."""
    n = len(m.speed_mps)
    std = list(m.wz_std) if len(m.wz_std) == n else [0.0] * n
    seeds = list(m.seeds) if len(m.seeds) == n else [0] * n
    return SpeedCurve(speed_mps=tuple(m.speed_mps), wz_mean=tuple(m.wz_mean),
                      wz_std=tuple(std), seeds=tuple(int(s) for s in seeds))
