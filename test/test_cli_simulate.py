"""trc simulate and the interaction_sim node: the table's statistics, its use, bad input."""
import json
import statistics

import pytest

from trc_monitor.cli import main
from trc_monitor.prediction.table import read_prediction_table

ARGS = ['simulate', '--line', 'isfahan_line1_fst', '--vehicle', 'isfahan_metro',
        '--segments', 'S01', '--seeds', '2']


@pytest.fixture(scope='module')
def table(tmp_path_factory):
    out = tmp_path_factory.mktemp('sim') / 'table.json'
    import contextlib
    import io
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
        assert main(ARGS + ['--speeds-kmh', '30,50', '--out', str(out), '--json']) == 0
    return out, json.loads(buf.getvalue())


def test_json_rows_carry_mean_and_spread_of_the_seed_runs(table):
    _, doc = table
    assert doc['source'] == 'simulation' and doc['model_version'].startswith('trc-interaction')
    rows = doc['segments']
    assert [(r['segment_id'], r['speed_kmh']) for r in rows] == [('S01', 30.0), ('S01', 50.0)]
    for r in rows:
        assert {'segment_id', 'speed_kmh', 'wz_mean', 'wz_std', 'seeds'} <= set(r)
        assert r['seeds'] == 2 == len(r['wz_runs'])
        assert r['wz_mean'] == pytest.approx(statistics.fmean(r['wz_runs']), rel=1e-12)
        assert r['wz_std'] == pytest.approx(statistics.stdev(r['wz_runs']), rel=1e-12)
        # Isfahan FST, class 6: the field and the paper put W_z near 0.85-1.0 (Figure 9)
        assert 0.7 < r['wz_mean'] < 1.3
    # comfort falls with speed on the same profiles
    assert rows[1]['wz_mean'] > rows[0]['wz_mean']


def test_the_table_file_is_what_the_monitor_reads(table):
    path, doc = table
    t = read_prediction_table(path)
    curve = t.curves['S01']
    assert curve.speed_mps == pytest.approx((30 / 3.6, 50 / 3.6))
    wz, extrapolated = curve.at(40 / 3.6)
    mean = [r['wz_mean'] for r in doc['segments']]
    assert wz == pytest.approx(sum(mean) / 2) and not extrapolated


@pytest.mark.parametrize(('extra', 'match'), [
    (['--speeds-kmh', '0'], '--speeds-kmh: 0.0 must be > 0'),
    (['--speeds-kmh', 'fast'], "'fast' is not a number"),
    (['--speeds-kmh', '100'], 'segment S01 .40 m. at 100 km/h'),
])
def test_bad_input_is_one_error_line(capsys, extra, match):
    import re
    assert main(ARGS + extra) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith('error: ') and re.search(match, err)


def test_unknown_segment_is_named(capsys):
    assert main(['simulate', '--line', 'isfahan_line1_fst', '--vehicle', 'isfahan_metro',
                 '--segments', 'S99', '--speeds-kmh', '30']) == 2
    assert "'S99' is not a segment of isfahan_line1_fst" in capsys.readouterr().err


def test_interaction_sim_publishes_the_table_latched(table):
    rclpy = pytest.importorskip('rclpy')
    from rclpy.parameter import Parameter
    from trc_monitor_msgs.msg import SegmentPrediction

    from trc_monitor.ros.comfort_monitor import LATCHED_QOS
    from trc_monitor.ros.interaction_sim import InteractionSim
    path, doc = table
    rclpy.init()
    try:
        node = InteractionSim(parameter_overrides=[
            Parameter('table', value=str(path)), Parameter('line', value='isfahan_line1_fst')])
        try:
            assert node.pub.qos_profile.durability == LATCHED_QOS.durability
            assert [m.segment_id for m in node.messages] == ['S01']
            m = node.messages[0]
            assert m.source == SegmentPrediction.SOURCE_SIMULATION
            assert list(m.wz_mean) == pytest.approx([r['wz_mean'] for r in doc['segments']])
            assert (m.chainage_start_m, m.chainage_end_m) == (12329.0, 12369.0)
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown()
