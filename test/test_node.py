"""comfort_monitor in process: callbacks called directly, no spinning; real rclpy messages."""
import math

import numpy as np
import pytest
from ros_data import FS, G, imu_samples, odom_samples

rclpy = pytest.importorskip('rclpy')
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402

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
    ref = rolling_comfort(t, acc[:, 2] - G, WindowSettings(fs_hz=FS, reorder_s=0.005))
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
    for param, reason in ((Parameter('wz_warn', value=-1.0), 'wz_warn=-1.0 must be > 0'),
                          (Parameter('wz_error', value=1.0), 'wz_error=1.0 must be > wz_warn'),
                          (Parameter('line', value='other'), 'read-only'),
                          (Parameter('imu_timeout_s', value=0.0), 'imu_timeout_s=0.0')):
        res, = node.set_parameters([param])
        assert not res.successful and reason in res.reason
    assert node.core.alerts.s.wz_warn == 2.0


@pytest.mark.parametrize(('values', 'match'), [
    ({'vertical_axis': 'up'}, "vertical_axis='up'"),
    ({'line': 'nope'}, "line 'nope' is not in the catalog"),
    ({'prediction_source': 'table'}, 'needs prediction_table'),
    ({'grid_rate_hz': 30.0}, 'fs_hz=30.0 must be >= 60'),
    ({'chainage_direction': 2}, 'chainage_direction=2'),
    ({'imu_batch': 0}, 'imu_batch=0'),
    ({'imu_topic': ''}, "imu_topic=''"),
])
def test_bad_start_parameters_are_named(values, match):
    from trc_monitor.errors import TrcError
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
