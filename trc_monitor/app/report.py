"""A replay's results as rows: the per-segment report, alerts, JSON and CSV. No I/O here."""
from __future__ import annotations

import csv
import io
from collections.abc import Iterable
from typing import Any

from trc_monitor.app.replay import ReplayResult
from trc_monitor.app.rows import (
    FLEET_BLOCK_FIELDS,
    REPORT_SEGMENT_FIELDS,
    REPORT_WINDOW_FIELDS,
    block_values,
    segment_values,
    window_values,
)
from trc_monitor.base.enums import AlertLevel
from trc_monitor.comfort.iso2631 import Iso2631Result
from trc_monitor.comfort.sperling_time import wz_interval_total
from trc_monitor.monitor.alerts import Alert
from trc_monitor.monitor.core import BlockRecord, IndexRecord, SegmentRecord
from trc_monitor.monitor.outputs import clean

#: the columns of ``trc replay --csv`` (the one table: :mod:`trc_monitor.app.rows`)
SEGMENT_FIELDS = REPORT_SEGMENT_FIELDS


def segment_row(s: SegmentRecord) -> dict[str, Any]:
    """One traverse as a report row; no NaN or inf (trc_monitor.monitor.outputs)."""
    return segment_values(s, REPORT_SEGMENT_FIELDS)


def window_row(w: IndexRecord) -> dict[str, Any]:
    """One window as a report row; no NaN or inf (trc_monitor.monitor.outputs)."""
    return window_values(w, REPORT_WINDOW_FIELDS)


def block_row(b: BlockRecord) -> dict[str, Any]:
    """One EN 12299 5 s block as a report row (:data:`~trc_monitor.app.rows.BLOCK_TABLE`): C_c
    per axis (None where not measured), N_MV / N_VD on the block that closes a 5 min period."""
    return block_values(b)


def iso_row(r: Iso2631Result | None) -> dict[str, Any] | None:
    """The ISO 2631-1 evaluation of a run (None when not computed)."""
    if r is None:
        return None
    return clean({'curve': r.curve, 'duration_s': r.duration_s, 'aw_mps2': r.aw_mps2,
                  'peak_mps2': r.peak_mps2, 'crest_factor': r.crest_factor,
                  'mtvv_mps2': r.mtvv_mps2, 'vdv_mps175': r.vdv_mps175,
                  'mtvv_ratio': r.mtvv_ratio, 'vdv_ratio': r.vdv_ratio,
                  'basic_method_sufficient': r.basic_method_sufficient,
                  'reasons': list(r.reasons)})


NVD_BASIS = ('standing comfort from floor values only, on each block closing a 5 min period; '
             'formula not verified against EN 12299 (docs/standards-sources.md)')
NVA_NOT_COMPUTED = ('not computed: the seated comfort needs seat-pan and backrest '
                    'accelerations, which one floor IMU does not give')


def standards_json(res: ReplayResult) -> dict[str, Any]:
    """The ``standards`` section: ISO 2631-1 of the run, Sperling's interval total over the
    valid complete traverses, and the EN 12299 N_MV values of the run."""
    wz = [s.traverse.wz for s in res.segments
          if s.traverse.valid and s.traverse.complete and s.traverse.wz is not None]
    nmv = [b.block.nmv for b in res.blocks if b.block.nmv is not None]
    no_nmv = sum(b.block.period_end and b.block.nmv is None for b in res.blocks)
    return clean({
        'iso2631': {d: iso_row(r) for d, r in res.iso2631.items()},
        'sperling_interval_total': {
            'intervals': 'valid complete traverses', 'count': len(wz),
            'wz_total': wz_interval_total(wz) if wz else None},
        'en12299': {'blocks': len(res.blocks), 'valid_blocks': sum(b.valid for b in res.blocks),
                    'nmv_periods': len(nmv), 'periods_without_nmv': no_nmv,
                    'nmv_max': max(nmv) if nmv else None,
                    'nvd': NVD_BASIS, 'nva': NVA_NOT_COMPUTED},
    })


def alert_row(a: Alert) -> dict[str, Any]:
    """One alert as a report row: its level by name, its reason code, text and values."""
    return clean({'t_ns': a.t_ns, 'level': AlertLevel(a.level).name, 'reason': int(a.reason),
            'active': a.active, 'segment_id': a.segment_id, 'text': a.text, 'value': a.value,
            'threshold': a.threshold, 'wz_predicted': a.wz_predicted})


def plain(v: Any) -> Any:
    """numpy scalars to Python numbers, NaN and inf to None, recursively (standard JSON)."""
    return clean(v)


def replay_json(res: ReplayResult) -> dict[str, Any]:
    """The ``--json`` document: ``line``, ``segments``, ``alerts`` and what reading met."""
    rows = [window_row(w) for w in res.indices]
    valid = [r['wz_vertical'] for r in rows if r['wz_vertical'] is not None]
    return plain({
        'bag': str(res.bag), 'line': res.line, 'imu_topic': res.imu_topic,
        'odom_topic': res.odom_topic, 'decoder': res.decoder,
        'segments': [segment_row(s) for s in res.segments],
        'alerts': [alert_row(a) for a in res.alerts],
        'windows': rows,
        'window_summary': {'count': len(res.indices), 'valid': len(valid),
                           'wz_max': max(valid) if valid else None},
        'blocks': [block_row(b) for b in res.blocks],
        'standards': standards_json(res),
        'counters': res.counters, 'messages': res.report.messages,
        'problems': res.report.problems, 'stopped_at': res.report.stopped_at,
    })


def _csv(fields: tuple[str, ...], rows: Iterable[dict[str, Any]]) -> str:
    """A CSV table of ``rows`` under a header of ``fields``; a missing value is an empty field."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=fields, lineterminator='\n')
    w.writeheader()
    for row in rows:
        w.writerow({k: ('' if v is None else v) for k, v in row.items()})
    return buf.getvalue()


def segments_csv(res: ReplayResult) -> str:
    """The ``--csv`` table: a header of :data:`SEGMENT_FIELDS`, one row per traverse."""
    return _csv(SEGMENT_FIELDS, (segment_row(s) for s in res.segments))


#: the ``--blocks-csv`` header: the fleet blocks table's order (C_c x, y, z)
BLOCK_FIELDS = FLEET_BLOCK_FIELDS


def blocks_csv(res: ReplayResult) -> str:
    """The EN 12299 blocks as CSV (``block_row``); a missing value is an empty field."""
    return _csv(BLOCK_FIELDS, (block_row(b) for b in res.blocks))


#: the columns of a traverse that the text report shows (the output rule needs wz_measured)
TEXT_SEGMENT_FIELDS = ('segment_id', 'chainage_start_m', 'chainage_end_m', 'speed_kmh',
                       'wz_measured', 'wz_predicted', 'deviation_ratio', 'valid', 'complete',
                       'reason')


def _fmt(v: float | None, spec: str) -> str:
    return '-' if v is None else format(v, spec)


def text_report(res: ReplayResult) -> list[str]:
    """The lines ``trc replay`` prints: one per segment traverse, then alerts and problems."""
    n_imu = res.report.messages.get(res.imu_topic, 0)
    n_odom = res.report.messages.get(res.odom_topic, 0)
    out = [f'{res.bag}: line {res.line}; {n_imu} IMU ({res.imu_topic}) and {n_odom} odometry '
           f'({res.odom_topic}) messages']
    out.append(f'  {"segment":<8} {"chainage m":>17} {"km/h":>6} {"W_z meas":>8} '
               f'{"W_z pred":>8} {"dev %":>7}  status')
    for s in res.segments:
        r = segment_values(s, TEXT_SEGMENT_FIELDS)      # those of segment_row, no others
        ratio = r['deviation_ratio']
        status = 'ok' if r['valid'] and r['complete'] else (
            r['reason'] or ('partial' if r['valid'] else 'invalid'))
        out.append(f'  {r["segment_id"]:<8} {r["chainage_start_m"]:>8.1f}-'
                   f'{r["chainage_end_m"]:<8.1f} {_fmt(r["speed_kmh"], "6.1f")} '
                   f'{_fmt(r["wz_measured"], "8.3f")} {_fmt(r["wz_predicted"], "8.3f")} '
                   f'{_fmt(None if ratio is None else 100 * ratio, "+7.1f")}  {status}')
    raised = [a for a in res.alerts if a.active]
    out.append(f'alerts: {len(raised)} raised' + (':' if raised else ''))
    for a in raised:
        out.append(f'  {a.t_ns * 1e-9:.3f} s {AlertLevel(a.level).name} '
                   f'{a.segment_id or "-"}: {a.text}')
    for p in res.report.problems:
        out.append(f'note: {p}')
    return out
