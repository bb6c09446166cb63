"""app/rows.py: the one record -> row table. The fleet's Parquet schema is the one docs/fleet.md
documents, and a traverse's report row and fleet row give the same quantity the same value."""
import re
from pathlib import Path

import pytest

from trc_monitor.app.fleet.pipeline import TRAVERSE_COLUMNS, WINDOW_COLUMNS, _schemas
from trc_monitor.app.replay import replay_bag
from trc_monitor.app.rows import (
    FLEET_TRAVERSE_FIELDS,
    FLEET_WINDOW_FIELDS,
    REPORT_SEGMENT_FIELDS,
    REPORT_WINDOW_FIELDS,
    segment_values,
    window_values,
)

ROOT = Path(__file__).resolve().parents[1]
ARROW = {'string': 'string', 'int64': 'int64', 'float64': 'double', 'bool': 'bool'}


def documented(table):
    """name -> type of a column table of docs/fleet.md (``**`table`**`` section)."""
    text = (ROOT / 'docs' / 'fleet.md').read_text()
    body = text.split(f'**`{table}`**', 1)[1].split('\n\n', 2)[1]
    out = {}
    for line in body.splitlines()[2:]:
        cells = [c.strip() for c in line.strip('|').split('|')]
        names = re.findall(r'`(\w+)`', cells[0])
        types = [t.strip() for t in cells[1].split(',')] if cells[1] else []
        if types == ['partition'] or not types:
            continue
        if len(types) == 1:
            types = types * len(names)
        elif len(types) == 2 and len(names) == 3:   # 'string, float64' for id, start, end
            types = [types[0], types[1], types[1]]
        out.update(zip(names, types))
    return out


@pytest.mark.parametrize('which', ['windows', 'traverses'])
def test_the_parquet_schema_is_the_documented_one(which):
    schema = dict(zip(('windows', 'traverses'), _schemas()))[which]
    doc = documented(which)
    if which == 'traverses':
        doc.update(bag='string', vehicle_id='string', run_id='string')
    assert schema.names == list(WINDOW_COLUMNS if which == 'windows' else TRAVERSE_COLUMNS)
    assert {f.name: str(f.type) for f in schema} == {k: ARROW[v] for k, v in doc.items()}


@pytest.fixture(scope='module')
def replayed():
    return replay_bag(ROOT / 'bags' / 'isfahan_line1_50kmh').result


def test_report_and_fleet_rows_agree_on_every_shared_column(replayed):
    segments = [s for s in replayed.segments if s.speed is not None]
    assert len(segments) >= 9 and replayed.indices
    for s in segments:
        rep = segment_values(s, REPORT_SEGMENT_FIELDS)
        fleet = segment_values(s, FLEET_TRAVERSE_FIELDS)
        assert list(rep) == list(REPORT_SEGMENT_FIELDS)
        assert list(fleet) == list(FLEET_TRAVERSE_FIELDS)
        for k in set(rep) & set(fleet):
            assert rep[k] == fleet[k], k
        assert rep['speed_kmh'] == pytest.approx(3.6 * fleet['speed_mean_mps'], rel=1e-12)
        # the bag was recorded at 50 km/h (bags/README.md)
        assert rep['speed_kmh'] == pytest.approx(50.0, abs=1.0)
        assert rep['prediction_source'] == 'paper_model'
    for w in replayed.indices:
        rep, fleet = window_values(w, REPORT_WINDOW_FIELDS), window_values(w, FLEET_WINDOW_FIELDS)
        for k in set(rep) & set(fleet):
            assert rep[k] == fleet[k], k
        if fleet['speed_mps'] is not None:
            assert rep['speed_kmh'] == pytest.approx(3.6 * fleet['speed_mps'], rel=1e-12)


def test_a_field_that_is_no_column_is_a_key_error(replayed):
    with pytest.raises(KeyError, match='speed_kph'):
        segment_values(replayed.segments[0], ('segment_id', 'speed_kph'))


def _non_finite(records, inner):
    """Copies of a few records with a NaN and an inf W_z (the output rule's case), added."""
    from dataclasses import replace
    out = list(records)
    for k, bad in ((0, float('nan')), (1, float('inf'))):
        r = records[k]
        out.append(replace(r, **{inner: replace(getattr(r, inner), wz=bad)}))
    return out


@pytest.mark.parametrize('fields', [FLEET_WINDOW_FIELDS, REPORT_WINDOW_FIELDS,
                                    ('t_start_ns', 'reason'), ('segment_id',)])
def test_window_columns_are_the_rows_of_window_values_by_column(replayed, fields):
    from trc_monitor.app.rows import window_columns
    records = _non_finite(replayed.indices, 'vertical')
    rows = [window_values(w, fields) for w in records]
    assert any(r.get('reason') == 'non_finite' for r in rows) or 'reason' not in fields
    cols = window_columns(records, fields)
    assert list(cols) == list(fields)
    assert cols == {f: [r[f] for r in rows] for f in fields}


@pytest.mark.parametrize('fields', [FLEET_TRAVERSE_FIELDS, REPORT_SEGMENT_FIELDS,
                                    ('valid', 'segment_id')])
def test_segment_and_block_columns_are_their_rows_by_column(replayed, fields):
    from trc_monitor.app.rows import (
        FLEET_BLOCK_FIELDS,
        REPORT_BLOCK_FIELDS,
        block_columns,
        block_values,
        segment_columns,
    )
    records = _non_finite(replayed.segments, 'traverse')
    rows = [segment_values(s, fields) for s in records]
    assert rows[-1]['valid'] is False and rows[-2]['valid'] is False
    assert segment_columns(records, fields) == {f: [r[f] for r in rows] for f in fields}
    assert replayed.blocks
    for bf in (FLEET_BLOCK_FIELDS, REPORT_BLOCK_FIELDS):
        rows = [block_values(b, bf) for b in replayed.blocks]
        assert block_columns(replayed.blocks, bf) == {f: [r[f] for r in rows] for f in bf}
    assert segment_columns([], fields) == {f: [] for f in fields}
