"""comfort_monitor in process: callbacks called directly, no spinning; real rclpy messages."""
import math

import numpy as np
import pytest
from ros_data import FS, G, imu_samples, odom_samples

rclpy = pytest.importorskip('rclpy')
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402

from trc_monitor.comfort.resample import GridSettings  # noqa: E402
from trc_monitor.comfort.rolling import WindowSettings, rolling_comfort  # noqa: E402
from trc_monitor.monitor.config import build_config  # noqa: E402
from trc_monitor.ros.comfort_monitor import ComfortMonitor  # noqa: E402
from trc_monitor.ros.convert import to_time  # noqa: E402


class Spy:
    def __init__(self):
        self.msgs = []

    def publish(self, msg):
        self.msgs.append(msg)


@pytest.fixture(scope='module')
def ros():
    rclpy.init()
    yield
    rclpy.shutdown()


@pytest.fixture
def node(ros):
    n = ComfortMonitor(parameter_overrides=[
        Parameter('line', value='tehran_line1'), Parameter('vehicle', value='tehran_metro'),
        Parameter('start_chainage_m', value=0.0)])
    for name in ('pub_index', 'pub_segment', 'pub_alert', 'pub_diag'):
        setattr(n, name, Spy())
    yield n
    n.destroy_node()


def imu_msg(t_ns, a):
    m = Imu()
    m.header.stamp = to_time(int(t_ns))
    m.header.frame_id = 'carbody_imu'
    m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = map(float, a)
    return m


def odom_msg(t_ns, v, x):
    m = Odometry()
    m.header.stamp = to_time(int(t_ns))
    m.twist.twist.linear.x = float(v)
    m.pose.pose.position.x = float(x)
    return m


def test_node_numbers_are_the_core_numbers(node):
    t, acc = imu_samples(10.0)
    ot, ov, ox = odom_samples(10.0)
    k = 0
    for i in range(t.size):
        while k < ot.size and ot[k] <= t[i]:
            node.on_odom(odom_msg(ot[k], ov[k], ox[k]))
            k += 1
        node.on_imu(imu_msg(t[i], acc[i]))
    node.shutdown()
    got = node.pub_index.msgs
    ref = rolling_comfort(t, acc[:, 2] - G, WindowSettings(grid=GridSettings(fs_hz=FS,
                                                                             reorder_s=0.005)
                                                           ))
    assert len(got) == len(ref) == 6
    np.testing.assert_allclose([m.wz_vertical for m in got], ref.wz, rtol=1e-12)
    m = got[2]                                 # window [2 s, 7 s): 105 m at the end, S03
    assert m.header.frame_id == 'carbody_imu' and m.valid_vertical and m.segment_id == 'S03'
    assert m.chainage_m == pytest.approx(105.0) and m.speed_mps == pytest.approx(15.0)
    assert m.prediction_source == m.SOURCE_PAPER_MODEL and m.wz_predicted > 0
    assert m.window_s == pytest.approx(5.0)
    segs = node.pub_segment.msgs
    assert [s.segment_id for s in segs] == ['S01', 'S02', 'S03', 'S04']
    assert segs[1].complete and segs[1].valid and segs[1].sample_count == round(40 / 15 * FS)
    assert segs[1].deviation == pytest.approx(segs[1].wz_measured - segs[1].wz_predicted)


def test_raw_cdr_path_equals_the_message_path(ros):
    from rclpy.serialization import serialize_message
    t, acc = imu_samples(6.0)
    nodes = []
    for raw in (False, True):
        n = ComfortMonitor(parameter_overrides=[Parameter('raw_imu', value=raw)])
        n.pub_index = Spy()
        for i in range(t.size):
            msg = imu_msg(t[i], acc[i])
            n.on_imu_raw(serialize_message(msg)) if raw else n.on_imu(msg)
        n.flush_imu()
        nodes.append(n)
    a, b = (n.pub_index.msgs for n in nodes)
    assert len(a) == len(b) == 1
    assert a[0].wz_vertical == b[0].wz_vertical and b[0].header.frame_id == 'carbody_imu'
    nodes[1].on_imu_raw(b'\x00\x01\x00\x00' + bytes(20))     # truncated: dropped, counted
    assert nodes[1].bad_imu_messages == 1
    for n in nodes:
        n.destroy_node()


def test_raw_odometry_equals_the_message_path_and_a_bad_one_is_counted(ros):
    """The Odometry subscription takes CDR bytes (rclpy drops, uncounted, a message it cannot
    deserialize): the same windows as the message path, and a cut message counted, named in
    the odometry diagnostics."""
    from rclpy.serialization import serialize_message
    t, acc = imu_samples(6.0)
    ot, ov, ox = odom_samples(6.0)
    nodes = []
    for raw in (False, True):
        n = ComfortMonitor(parameter_overrides=[
            Parameter('line', value='tehran_line1'), Parameter('start_chainage_m', value=0.0)])
        n.pub_index, n.pub_diag = Spy(), Spy()
        k = 0
        for i in range(t.size):
            while k < ot.size and ot[k] <= t[i]:
                msg = odom_msg(ot[k], ov[k], ox[k])
                n.on_odom_raw(serialize_message(msg)) if raw else n.on_odom(msg)
                k += 1
            n.on_imu(imu_msg(t[i], acc[i]))
        n.flush_imu()
        nodes.append(n)
    a, b = (n.pub_index.msgs for n in nodes)
    assert len(a) == len(b) >= 1
    assert [(m.chainage_m, m.speed_mps, m.segment_id) for m in a] == [
        (m.chainage_m, m.speed_mps, m.segment_id) for m in b]
    assert b[-1].segment_id and b[-1].speed_mps == pytest.approx(float(ov[0]))
    full = serialize_message(odom_msg(ot[-1] + 10**7, 10.0, 0.0))
    nodes[1].publish_diagnostics()
    nodes[1].on_odom_raw(full[:200])                          # cut: dropped, counted
    assert nodes[1].bad_odometry_messages == 1
    nodes[1].publish_diagnostics()
    status = {s.name.split(': ')[-1]: s for s in nodes[1].pub_diag.msgs[-1].status}['odometry']
    assert '1 undecodable Odometry messages dropped' in status.message
    assert ('bad_odometry_messages', '1') in [(v.key, v.value) for v in status.values]
    for n in nodes:
        n.destroy_node()


def test_diagnostics_go_stale_without_data(node):
    clock = {'now': 5_000_000_000}
    node.now_ns = lambda: clock['now']
    t, acc = imu_samples(1.0)
    for i in range(t.size):
        node.on_imu(imu_msg(t[i], acc[i]))
    node.on_odom(odom_msg(t[-1], 10.0, 0.0))
    node.publish_diagnostics()
    sts = {s.name: s for s in node.pub_diag.msgs[-1].status}
    assert sorted(sts) == ['/comfort_monitor: comfort', '/comfort_monitor: imu input',
                           '/comfort_monitor: odometry', '/comfort_monitor: prediction source']
    imu = sts['/comfort_monitor: imu input']
    assert imu.level == bytes([0]) and imu.hardware_id == 'carbody_imu', imu.message
    clock['now'] += 2_000_000_000
    node.publish_diagnostics()
    sts = {s.name: s for s in node.pub_diag.msgs[-1].status}
    assert sts['/comfort_monitor: imu input'].level == bytes([3])
    assert 'no IMU within' in sts['/comfort_monitor: imu input'].message
    assert sts['/comfort_monitor: odometry'].level == bytes([3])


def test_bad_parameter_changes_are_rejected_with_a_reason(node):
    ok, = node.set_parameters([Parameter('wz_warn', value=2.0)])
    assert ok.successful and node.core.alerts.s.wz_warn == 2.0
    for param, reason in ((Parameter('wz_warn', value=-1.0),
                           'wz_warn=-1.0 must be within [0.01, 10]'),
                          (Parameter('wz_warn', value=10.5), 'wz_warn=10.5 must be within'),
                          (Parameter('wz_warn', value='x'), "wz_warn='x' must be a number"),
                          (Parameter('wz_error', value=1.0), 'wz_error=1.0 must be > wz_warn'),
                          (Parameter('line', value='other'), 'read-only'),
                          (Parameter('imu_timeout_s', value=0.0), 'imu_timeout_s=0.0'),
                          # rclpy's own parameter: its type named, not "unknown parameter"
                          (Parameter('use_sim_time', value=1),
                           'use_sim_time=1 must be a bool, not integer')):
        res, = node.set_parameters([param])
        assert not res.successful and reason in res.reason
    assert node.core.alerts.s.wz_warn == 2.0
    ok, = node.set_parameters([Parameter('wz_warn', value=3)])     # an integer for a double
    assert ok.successful and node.core.alerts.s.wz_warn == 3.0
    assert node.get_parameter('wz_warn').type_ == Parameter.Type.DOUBLE


def test_descriptors_carry_the_bounds_of_the_one_table(node):
    from trc_monitor.monitor.config import PARAMETERS
    for name, spec in PARAMETERS.items():
        d = node.describe_parameter(name)
        assert d.read_only is (not spec.dynamic), name
        if spec.choices:
            assert all(str(c) in d.description for c in spec.choices), name
        if spec.kind is float and spec.low is not None and not spec.nan_ok:
            (r,) = d.floating_point_range
            assert (r.from_value, r.to_value) == (spec.low, spec.high), name
        elif spec.kind is int and spec.low is not None:
            (r,) = d.integer_range
            assert (r.from_value, r.to_value) == (spec.low, spec.high), name
    (r,) = node.describe_parameter('chainage_direction').integer_range
    assert [v for v in range(-5, 6) if r.from_value <= v <= r.to_value
            and (v - r.from_value) % r.step == 0] == [-1, 1]


def test_every_bound_is_checked_by_build_config():
    from trc_monitor.base.errors import TrcError
    from trc_monitor.monitor.config import PARAMETERS
    checked = 0
    for name, spec in PARAMETERS.items():
        if spec.low is None:
            continue
        step = 1 if spec.kind is int else max(abs(spec.low), abs(spec.high), 1.0) * 1e-3
        for bad in (spec.low - step, spec.high + step):
            with pytest.raises(TrcError, match=f'{name}={bad!r} must be within'):
                build_config({name: bad})
            checked += 1
    assert checked >= 40
    with pytest.raises(TrcError, match="executor='fast' must be one of 'events', 'single'"):
        build_config({'executor': 'fast'})
    with pytest.raises(TrcError, match='imu_batch=2.5 must be an integer'):
        build_config({'imu_batch': 2.5})
    # 1e20 (20 digits in a parameter file) is beyond int64, and the parsers give a double
    with pytest.raises(TrcError, match=r'imu_batch=1e\+20 must be an integer within \[1, '):
        build_config({'imu_batch': 1e20})
    with pytest.raises(TrcError, match=r'imu_batch=32.0 must be an integer$'):
        build_config({'imu_batch': 32.0})           # a whole float in range: no "this large"
    assert build_config({'wz_warn': 2}).settings.alerts.wz_warn == 2.0


@pytest.mark.parametrize(('values', 'match'), [
    ({'vertical_axis': 'up'}, "vertical_axis='up'"),
    ({'line': 'nope'}, "line 'nope' is not in the catalog"),
    ({'prediction_source': 'table'}, 'needs prediction_table'),
    ({'grid_rate_hz': 30.0}, r'grid_rate_hz=30.0 must be within \[60, 10000\]'),
    ({'chainage_direction': 2}, 'chainage_direction=2'),
    ({'imu_batch': 0}, 'imu_batch=0'),
    ({'imu_topic': ''}, "imu_topic=''"),
])
def test_bad_start_parameters_are_named(values, match):
    from trc_monitor.base.errors import TrcError
    with pytest.raises(TrcError, match=match):
        build_config(values)


def test_a_non_finite_sample_is_counted_not_raised(node):
    t, acc = imu_samples(1.0)
    acc[5, 2] = math.nan
    for i in range(t.size):
        node.on_imu(imu_msg(t[i], acc[i]))
    node.flush_imu()
    assert node.core.nonfinite == 1


def test_segment_prediction_messages_override_per_segment(node):
    from trc_monitor_msgs.msg import SegmentPrediction
    m = SegmentPrediction()
    m.source, m.model_version, m.line, m.segment_id = (SegmentPrediction.SOURCE_SIMULATION,
                                                       'sim/1', 'tehran_line1', 'S02')
    m.speed_mps, m.wz_mean, m.wz_std, m.seeds = [10.0, 20.0], [1.0, 2.0], [0.1, 0.1], [4, 4]
    node.on_prediction(m)
    hit = node.store.lookup('S02', 15.0)
    assert (hit.wz, hit.source, hit.version) == (1.5, SegmentPrediction.SOURCE_SIMULATION,
                                                 'sim/1')
    assert node.store.lookup('S03', 15.0).source == SegmentPrediction.SOURCE_PAPER_MODEL
    m.wz_mean = [3.0, 3.0]                   # the last one wins
    node.on_prediction(m)
    assert node.store.lookup('S02', 15.0).wz == 3.0
    m.speed_mps = [20.0, 10.0]               # not increasing: rejected, the old one kept
    node.on_prediction(m)
    assert node.store.lookup('S02', 15.0).wz == 3.0


def test_launcher_rejects_an_unknown_node(capsys):
    from trc_monitor.ros.launch import main
    assert main(['no_such_node']) == 2
    assert "unknown node 'no_such_node'" in capsys.readouterr().err


def test_docs_give_every_parameter_with_its_bounds():
    from pathlib import Path

    from trc_monitor.monitor.config import PARAMETERS
    doc = (Path(__file__).resolve().parents[1] / 'docs' / 'monitor.md').read_text()
    rows = {ln.split('|')[1].strip().strip('`'): ln for ln in doc.splitlines()
            if ln.startswith('| `')}
    for name, spec in PARAMETERS.items():
        assert name in rows, name
        row = rows[name]
        assert ('yes' if spec.dynamic else 'no') in row.split('|')[4], name
        if spec.choices:
            assert all(f'`{c}`' in row for c in spec.choices), name
        elif spec.low is not None and not spec.nan_ok:
            assert f'| {spec.low:g} to {spec.high:g} |' in row, name


def test_managed_node_shutdown_from_active_publishes_what_the_stream_held(ros):
    from rclpy.lifecycle import TransitionCallbackReturn

    from trc_monitor.ros.managed_monitor import ManagedComfortMonitor
    ok = TransitionCallbackReturn.SUCCESS
    n = ManagedComfortMonitor(parameter_overrides=[
        Parameter('line', value='tehran_line1'), Parameter('vehicle', value='tehran_metro'),
        Parameter('start_chainage_m', value=0.0)])
    try:
        assert n.trigger_configure() == ok and n.configured
        assert n.trigger_activate() == ok and n.active
        n.pub_index, n.pub_segment = Spy(), Spy()
        t, acc = imu_samples(6.0)
        ot, ov, ox = odom_samples(6.0)
        for k in range(ot.size):
            n.on_odom(odom_msg(ot[k], ov[k], ox[k]))
        for i in range(t.size):
            n.on_imu(imu_msg(t[i], acc[i]))
        before = len(n.pub_segment.msgs)
        assert n.trigger_shutdown() == ok
        assert len(n.pub_segment.msgs) > before             # the open traverse went out
        assert not n.active and not n.configured
    finally:
        n.destroy_node()


def test_a_bad_baseline_leaves_the_node_on_its_fallback_and_a_message_brings_one(ros, tmp_path):
    import json

    from trc_monitor_msgs.msg import SegmentPrediction
    f = tmp_path / 'baseline.json'
    f.write_text(json.dumps({
        'format': 'trc_monitor/baseline', 'schema_version': 1, 'line': 'isfahan_line1',
        'segments': [{'segment_id': 'S02', 'ln_wz_ref': 0.0, 'speed_ref_mps': 12.0,
                      'speed_exponent': 1.0, 'spread': 0.05, 'n': 40, 'speed_min_mps': 8.0,
                      'speed_max_mps': 18.0}]}), encoding='utf-8')
    n = ComfortMonitor(parameter_overrides=[
        Parameter('line', value='tehran_line1'), Parameter('vehicle', value='tehran_metro'),
        Parameter('prediction_source', value='baseline'),
        Parameter('prediction_baseline', value=str(f)),
        Parameter('prediction_fallback', value='paper_model')])
    try:                                     # a baseline of another line: the paper model answers
        assert n.store.lookup('S02', 15.0).source == SegmentPrediction.SOURCE_PAPER_MODEL
        m = SegmentPrediction()
        m.source, m.model_version, m.line, m.segment_id = (SegmentPrediction.SOURCE_BASELINE,
                                                           'baseline x', 'tehran_line1', 'S02')
        # wz_std = wz (exp(spread) - 1): the spread 0.05 comes back from the message
        m.speed_mps, m.wz_mean = [10.0, 20.0], [1.0, 2.0]
        m.wz_std, m.seeds = [math.expm1(0.05), 2 * math.expm1(0.05)], [40, 40]
        n.on_prediction(m)
        hit = n.store.lookup('S02', 15.0)
        assert hit.source == SegmentPrediction.SOURCE_BASELINE
        assert hit.wz == 1.5 and hit.spread == pytest.approx(0.05)
    finally:
        n.destroy_node()


def test_a_change_of_the_imu_frame_is_counted_and_named(node):
    """Two sensors on one topic (or one re-configured) mix in the windows: each change of
    frame_id is counted, and the IMU diagnostics warn naming it."""
    t, acc = imu_samples(0.5)
    node.publish_diagnostics()
    for i in range(t.size):
        m = imu_msg(t[i], acc[i])
        m.header.frame_id = 'carbody_imu' if i < 100 or i >= 200 else 'bogie_imu'
        node.on_imu(m)
    assert node.imu_frame_changes == 2
    node.publish_diagnostics()
    status = {s.name.split(': ')[-1]: s for s in node.pub_diag.msgs[-1].status}['imu input']
    assert '2 changes of the Imu frame_id' in status.message
    assert ('imu_frame_changes', '2') in [(v.key, v.value) for v in status.values]


def test_changes_to_and_from_an_empty_frame_id_count_too(node):
    t, acc = imu_samples(0.1)
    for i, frame in enumerate(['', '', 'imu_a', '', 'imu_a', 'imu_a', '']):
        m = imu_msg(t[i], acc[i])
        m.header.frame_id = frame
        node.on_imu(m)
    assert node.imu_frame_changes == 4              # the first message's frame is no change
