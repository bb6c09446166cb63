"""The one record -> row mapping that the JSON and CSV reports and the fleet Parquet share.

Every column is named and typed once, here: :data:`WINDOW_TABLE` for a rolling window
(:class:`~trc_monitor.monitor.core.IndexRecord`), :data:`SEGMENT_TABLE` for a segment
traverse (:class:`~trc_monitor.monitor.core.SegmentRecord`), :data:`BLOCK_TABLE` for an
EN 12299 5 s block (:class:`~trc_monitor.monitor.core.BlockRecord`). :func:`window_values`,
:func:`segment_values` and :func:`block_values` give every column of one record under the
output rule (no NaN or inf: ``None``; a non-finite W_z makes the row not valid). Each output
then picks its columns: the ``REPORT_*_FIELDS`` for ``trc replay --json/--csv``, the
``FLEET_*_FIELDS`` for the fleet dataset (docs/fleet.md), whose Arrow schema
:func:`arrow_schema` builds from the same table.

The speed is one quantity with two public spellings that docs and users rely on: the report's
``speed_kmh`` (the paper's unit) and the fleet's SI ``speed_mps`` / ``speed_mean_mps``; each is
one column here, computed from the same record field.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from trc_monitor.monitor.core import BlockRecord, IndexRecord, SegmentRecord
from trc_monitor.monitor.outputs import finite_or_none
from trc_monitor.monitor.predictions import SOURCE_NAMES, Lookup

ColumnKind = Literal['float', 'int', 'str', 'bool']
KMH_PER_MPS = 3.6


@dataclass(frozen=True, kw_only=True)
class Column:
    """One output column: its name, its type and how a record gives its value.

    Attributes
    ----------
    name : str
        The key (JSON), header (CSV) and column name (Parquet).
    kind : {'float', 'int', 'str', 'bool'}
        Its type; a float may be ``None`` (null), never NaN.
    get : callable
        The record to the raw value (before the output rule).
    """

    name: str
    kind: ColumnKind
    get: Callable[[Any], Any]


def source_name(p: Lookup | None) -> str:
    """The prediction source of a row: its label (``'paper_model'``, ...), '' without one.

    A code that has no label (a newer sender) is written as its number, never dropped.
    """
    return '' if p is None else SOURCE_NAMES.get(p.source, str(p.source))


def _speed_kmh(mps: float | None) -> float | None:
    return None if mps is None else mps * KMH_PER_MPS


def _mean_speed(s: SegmentRecord) -> float | None:
    return None if s.speed is None else s.speed[0]


def _w(name: str, kind: ColumnKind, get: Callable[[IndexRecord], Any]) -> Column:
    return Column(name=name, kind=kind, get=get)


def _s(name: str, kind: ColumnKind, get: Callable[[SegmentRecord], Any]) -> Column:
    return Column(name=name, kind=kind, get=get)


#: every column a rolling window gives, by name
WINDOW_TABLE: dict[str, Column] = {c.name: c for c in (
    _w('t_start_ns', 'int', lambda w: w.t_start_ns),
    _w('t_end_ns', 'int', lambda w: w.t_end_ns),
    _w('wz_vertical', 'float', lambda w: w.vertical.wz),
    _w('valid', 'bool', lambda w: w.vertical.valid),
    _w('reason', 'str', lambda w: w.vertical.reason),
    _w('wz_lateral', 'float', lambda w: None if w.lateral is None else w.lateral.wz),
    _w('speed_kmh', 'float', lambda w: _speed_kmh(w.speed_mps)),
    _w('speed_mps', 'float', lambda w: w.speed_mps),
    _w('chainage_m', 'float', lambda w: w.chainage_m),
    _w('segment_id', 'str', lambda w: w.segment_id),
    _w('wz_predicted', 'float', lambda w: None if w.prediction is None else w.prediction.wz),
)}

#: every column a segment traverse gives, by name
SEGMENT_TABLE: dict[str, Column] = {c.name: c for c in (
    _s('segment_id', 'str', lambda s: s.traverse.segment_id),
    _s('chainage_start_m', 'float', lambda s: s.chainage_start_m),
    _s('chainage_end_m', 'float', lambda s: s.chainage_end_m),
    _s('wz_measured', 'float', lambda s: s.traverse.wz),
    _s('wz_predicted', 'float', lambda s: None if s.prediction is None else s.prediction.wz),
    _s('deviation', 'float', lambda s: s.deviation),
    _s('deviation_ratio', 'float', lambda s: s.deviation_ratio),
    _s('speed_kmh', 'float', lambda s: _speed_kmh(_mean_speed(s))),
    _s('speed_mean_mps', 'float', _mean_speed),
    _s('complete', 'bool', lambda s: s.traverse.complete),
    _s('valid', 'bool', lambda s: s.traverse.valid),
    _s('reason', 'str', lambda s: s.traverse.reason),
    _s('entry_chainage_m', 'float', lambda s: s.traverse.entry_chainage_m),
    _s('exit_chainage_m', 'float', lambda s: s.traverse.exit_chainage_m),
    _s('t_start_ns', 'int', lambda s: s.traverse.t_start_ns),
    _s('t_end_ns', 'int', lambda s: s.traverse.t_end_ns),
    _s('n_samples', 'int', lambda s: s.traverse.n_samples),
    _s('prediction_source', 'str', lambda s: source_name(s.prediction)),
    _s('prediction_version', 'str', lambda s: '' if s.prediction is None
       else s.prediction.version),
    _s('extrapolated', 'bool', lambda s: False if s.prediction is None
       else s.prediction.extrapolated),
)}

#: the columns that say which bag, vehicle and run a fleet row came from (all strings)
def _b(name: str, kind: ColumnKind, get: Callable[[BlockRecord], Any]) -> Column:
    return Column(name=name, kind=kind, get=get)


#: an EN 12299 block: C_c per axis (None where the axis is not measured: no lateral axis),
#: N_MV, its class and N_VD on the block that closes a 5 min period, or there the reason
#: ('gap', 'no lateral axis') why that period has none
BLOCK_TABLE: dict[str, Column] = {c.name: c for c in (
    _b('t_start_ns', 'int', lambda b: b.block.t_start_ns),
    _b('t_end_ns', 'int', lambda b: b.block.t_end_ns),
    _b('valid', 'bool', lambda b: b.valid),
    _b('reason', 'str', lambda b: '' if b.valid else 'gap'),
    _b('cc_x_mps2', 'float', lambda b: b.block.cc_x_mps2 if b.lateral else None),
    _b('cc_y_mps2', 'float', lambda b: b.block.cc_y_mps2 if b.lateral else None),
    _b('cc_z_mps2', 'float', lambda b: b.block.cc_z_mps2),
    _b('nmv', 'float', lambda b: b.block.nmv),
    _b('nmv_class', 'str', lambda b: b.block.nmv_class),
    _b('nvd', 'float', lambda b: b.block.nvd),
    _b('period_reason', 'str', lambda b: b.block.period_reason),
)}
#: the block fields of the fleet's ``blocks`` table, and of the report (JSON, --blocks-csv)
FLEET_BLOCK_FIELDS = tuple(BLOCK_TABLE)
REPORT_BLOCK_FIELDS = ('t_start_ns', 't_end_ns', 'valid', 'reason', 'cc_z_mps2', 'cc_y_mps2',
                       'cc_x_mps2', 'nmv', 'nmv_class', 'nvd', 'period_reason')


IDENTITY_FIELDS = ('bag', 'vehicle_id', 'run_id')

#: ``trc replay --json``: the keys of a window and of a segment, in order
REPORT_WINDOW_FIELDS = ('t_start_ns', 't_end_ns', 'wz_vertical', 'valid', 'reason',
                        'wz_lateral', 'speed_kmh', 'chainage_m', 'segment_id', 'wz_predicted')
#: ``trc replay --csv`` and ``--json``: the columns of a segment traverse, in order
REPORT_SEGMENT_FIELDS = ('segment_id', 'chainage_start_m', 'chainage_end_m', 'wz_measured',
                         'wz_predicted', 'deviation', 'deviation_ratio', 'speed_kmh',
                         'complete', 'valid', 'reason', 'entry_chainage_m', 'exit_chainage_m',
                         't_start_ns', 't_end_ns', 'n_samples', 'prediction_source',
                         'prediction_version', 'extrapolated')
#: the fleet's ``windows`` table (docs/fleet.md), after :data:`IDENTITY_FIELDS`
FLEET_WINDOW_FIELDS = ('t_start_ns', 't_end_ns', 'wz_vertical', 'valid', 'reason',
                       'wz_lateral', 'speed_mps', 'chainage_m', 'segment_id', 'wz_predicted')
#: the fleet's ``traverses`` table (docs/fleet.md), after :data:`IDENTITY_FIELDS`
FLEET_TRAVERSE_FIELDS = ('segment_id', 'chainage_start_m', 'chainage_end_m', 't_start_ns',
                         't_end_ns', 'wz_measured', 'wz_predicted', 'deviation',
                         'deviation_ratio', 'speed_mean_mps', 'complete', 'valid', 'reason',
                         'n_samples', 'prediction_source', 'prediction_version')


def _rule(row: dict[str, Any], wz_key: str) -> dict[str, Any]:
    """The output rule: non-finite numbers become None; a non-finite W_z is not valid."""
    out = {k: finite_or_none(v) for k, v in row.items()}
    if out[wz_key] is None and row[wz_key] is not None:
        out['valid'] = False
        out['reason'] = out.get('reason') or 'non_finite'
    return out


def window_values(w: IndexRecord, fields: Sequence[str] = REPORT_WINDOW_FIELDS
                  ) -> dict[str, Any]:
    """The ``fields`` of one window (keys in that order), under the output rule.

    Raises
    ------
    KeyError
        A field that is no column of :data:`WINDOW_TABLE`.
    """
    cols = [WINDOW_TABLE[f] for f in fields]
    row = {c.name: c.get(w) for c in cols}
    row.setdefault('wz_vertical', w.vertical.wz)
    out = _rule(row, 'wz_vertical')
    return {f: out[f] for f in fields}


def segment_values(s: SegmentRecord, fields: Sequence[str] = REPORT_SEGMENT_FIELDS
                   ) -> dict[str, Any]:
    """The ``fields`` of one traverse (keys in that order), under the output rule.

    Raises
    ------
    KeyError
        A field that is no column of :data:`SEGMENT_TABLE`.
    """
    cols = [SEGMENT_TABLE[f] for f in fields]
    row = {c.name: c.get(s) for c in cols}
    row.setdefault('wz_measured', s.traverse.wz)
    out = _rule(row, 'wz_measured')
    return {f: out[f] for f in fields}


def block_values(b: BlockRecord, fields: Sequence[str] = REPORT_BLOCK_FIELDS
                 ) -> dict[str, Any]:
    """The ``fields`` of one EN 12299 block (keys in that order); no NaN or inf (None)."""
    return {f: finite_or_none(BLOCK_TABLE[f].get(b)) for f in fields}


def _columns(records: Sequence[Any], table: dict[str, Column], fields: Sequence[str],
             wz_key: str | None) -> dict[str, list[Any]]:
    """The ``fields`` of many records, by column, under the output rule of :func:`_rule`."""
    cols = {f: [finite_or_none(table[f].get(r)) for r in records] for f in fields}
    if wz_key is None or ('valid' not in cols and 'reason' not in cols):
        return cols
    wz = cols.get(wz_key)
    get = table[wz_key].get
    for i, r in enumerate(records):
        if (finite_or_none(get(r)) if wz is None else wz[i]) is None and get(r) is not None:
            if 'valid' in cols:
                cols['valid'][i] = False
            if 'reason' in cols:
                cols['reason'][i] = cols['reason'][i] or 'non_finite'
    return cols


def window_columns(records: Sequence[IndexRecord], fields: Sequence[str] = REPORT_WINDOW_FIELDS
                   ) -> dict[str, list[Any]]:
    """:func:`window_values` of every record, by column (``fields`` in order): a fleet table.

    Raises
    ------
    KeyError
        A field that is no column of :data:`WINDOW_TABLE`.
    """
    return _columns(records, WINDOW_TABLE, fields, 'wz_vertical')


def segment_columns(records: Sequence[SegmentRecord],
                    fields: Sequence[str] = REPORT_SEGMENT_FIELDS) -> dict[str, list[Any]]:
    """:func:`segment_values` of every record, by column (``fields`` in order)."""
    return _columns(records, SEGMENT_TABLE, fields, 'wz_measured')


def block_columns(records: Sequence[BlockRecord], fields: Sequence[str] = REPORT_BLOCK_FIELDS
                  ) -> dict[str, list[Any]]:
    """:func:`block_values` of every record, by column (``fields`` in order)."""
    return _columns(records, BLOCK_TABLE, fields, None)


def arrow_schema(columns: dict[str, Column], fields: Sequence[str]) -> Any:
    """The Arrow schema of a fleet table: :data:`IDENTITY_FIELDS` then ``fields``."""
    import pyarrow as pa
    kinds = {'float': pa.float64(), 'int': pa.int64(), 'str': pa.string(), 'bool': pa.bool_()}
    return pa.schema([(f, pa.string()) for f in IDENTITY_FIELDS]
                     + [(f, kinds[columns[f].kind]) for f in fields])
