"""Huge finite values and NaN never reach an output (issue 14 #2).

1e200 m/s^2 is finite (garbage bytes decode to such doubles) but beyond any accelerometer: the
core drops it like NaN and counts it; every output is standard JSON / CSV / Parquet null, and
messages carry valid false with a defined value instead of NaN.
"""
import csv
import dataclasses
import json
import math

import numpy as np
import pytest
from bag_data import sine_recording

from trc_monitor.app.report import window_row
from trc_monitor.base.errors import InputError
from trc_monitor.catalog.lines import get_line
from trc_monitor.cli import main
from trc_monitor.comfort.resample import GridSettings
from trc_monitor.comfort.rolling import WindowSettings
from trc_monitor.monitor.alerts import AlertEngine, AlertSettings
from trc_monitor.monitor.core import (
    ACCEL_LIMIT_MPS2,
    MonitorCore,
    MonitorOutput,
    MonitorSettings,
)
from trc_monitor.monitor.outputs import NO_VALUE, bounded, clean
from trc_monitor.monitor.position import PositionSettings
from trc_monitor.monitor.predictions import PredictionStore
from trc_monitor.storage.writer import write_recording

CUSTOM = {'trc_monitor.line': 'tehran_line1', 'trc_monitor.vehicle': 'tehran_metro',
          'trc_monitor.start_chainage_m': '0.0', 'trc_monitor.lateral_axis': 'none'}


def refuse(name):
    raise ValueError(f'non-standard JSON constant {name}')


def hostile_recording():
    rec = sine_recording(12.0, custom=CUSTOM)
    acc = rec.accel_mps2.copy()
    acc[1000, 2] = 1e200            # finite garbage
    acc[2000, 0] = -1e300
    acc[3000, 1] = math.inf
    acc[4000, 2] = math.nan
    acc[5000, 2] = ACCEL_LIMIT_MPS2 * 1.01     # just beyond 16 g
    return dataclasses.replace(rec, accel_mps2=acc)


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    return write_recording(tmp_path_factory.mktemp('h') / 'hostile', hostile_recording())


def core_run(rec):
    line = get_line('tehran_line1')
    core = MonitorCore(MonitorSettings(window=WindowSettings(grid=GridSettings(fs_hz=640.0,
                                                                               reorder_s=0.005)
                                                             ),
                                       position=PositionSettings(start_chainage_m=0.0)),
                       line, PredictionStore(line))
    out = MonitorOutput()
    for a in range(0, rec.imu_stamp_ns.size, 64):
        out.extend(core.push_imu(rec.imu_stamp_ns[a:a + 64], rec.accel_mps2[a:a + 64]))
    out.extend(core.finish())
    return core, out


def test_huge_values_are_dropped_and_counted_like_nan():
    core, out = core_run(hostile_recording())
    c = core.counters()
    assert c['out_of_range_samples'] == 3 and c['nonfinite_samples'] == 2
    assert out.indices and all(r.vertical.valid for r in out.indices)
    assert all(math.isfinite(r.vertical.wz) for r in out.indices)
    # a single dropped sample is bridged: W_z of a 0.3 m/s^2 sine stays a few tenths
    assert max(r.vertical.wz for r in out.indices) < 3.0


def test_the_limit_is_a_bounded_parameter():
    with pytest.raises(InputError, match='accel_limit_mps2=1000000.0 must be <= 1961.33'):
        MonitorSettings(window=WindowSettings(grid=GridSettings(fs_hz=640.0)
                                              ), accel_limit_mps2=1e6)
    with pytest.raises(InputError, match='speed_limit_mps=-1 must be > 0'):
        MonitorSettings(window=WindowSettings(grid=GridSettings(fs_hz=640.0)), speed_limit_mps=-1)


def test_replay_json_is_standard_and_csv_has_no_nan(bag, tmp_path, capsys):
    assert main(['replay', str(bag), '--json']) == 0
    doc = json.loads(capsys.readouterr().out, parse_constant=refuse)
    assert doc['counters']['out_of_range_samples'] == 3
    assert doc['counters']['nonfinite_samples'] == 2
    assert all(w['valid'] and w['wz_vertical'] < 3.0 for w in doc['windows'])
    out = tmp_path / 's.csv'
    assert main(['replay', str(bag), '--csv', str(out)]) == 0
    capsys.readouterr()
    text = out.read_text().lower()
    assert 'nan' not in text and 'inf' not in text
    assert list(csv.DictReader(out.open()))


def test_fleet_rows_have_no_nan(bag):
    from trc_monitor.app.fleet.pipeline import BagJob, process_bag
    res = process_bag(BagJob(path=str(bag), default_line='tehran_line1'))
    assert res.status == 'done', res.reason
    for table in (res.windows, res.traverses):
        for col, vals in table.items():
            for v in vals:
                assert not (isinstance(v, float) and not math.isfinite(v)), (col, v)


def test_output_rule_turns_a_non_finite_wz_invalid():
    _, out = core_run(sine_recording(8.0))
    rec = out.indices[0]
    bad = dataclasses.replace(rec, vertical=dataclasses.replace(rec.vertical, wz=math.nan))
    row = window_row(bad)
    assert row['wz_vertical'] is None and row['valid'] is False and row['reason']
    assert clean({'a': [math.inf, np.float64('nan'), 1.5]}) == {'a': [None, None, 1.5]}


def test_index_message_is_invalid_with_a_defined_value():
    pytest.importorskip('rclpy')
    from trc_monitor.ros.convert import index_msg
    _, out = core_run(sine_recording(8.0))
    rec = out.indices[0]
    bad = dataclasses.replace(rec, vertical=dataclasses.replace(rec.vertical, wz=math.inf),
                              lateral=None, speed_mps=None, chainage_m=None)
    m = index_msg(bad, frame_id='imu', line='tehran_line1')
    assert not m.valid_vertical and m.wz_vertical == NO_VALUE and m.reason_vertical
    assert m.speed_mps == NO_VALUE and m.chainage_m == 0.0
    assert m.wz_lateral == NO_VALUE and not m.valid_lateral and m.reason_lateral == 'disabled'
    good = index_msg(rec, frame_id='imu', line='tehran_line1')
    assert good.valid_vertical and good.wz_vertical == rec.vertical.wz


def test_alert_texts_have_bounded_numbers():
    eng = AlertEngine(AlertSettings(raise_windows=1))
    (a,) = eng.window(t_ns=0, wz=1e200, gap=False, segment_id='S01', fault='')
    assert '1.00e+200' in a.text and len(a.text) < 80
    (b,) = eng.traverse(t_ns=0, segment_id='S01', wz_measured=1e200, wz_predicted=2.0)
    assert len(b.text) < 120
    assert bounded(math.nan) == 'nan' and bounded(12.3456, 2) == '12.35'
