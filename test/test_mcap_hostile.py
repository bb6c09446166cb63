"""MCAP files that are not what they claim, written with the ``mcap`` library's own writer.

Found by a hostile review (2026-12-22): an unchunked message whose log time is 2^63 or more
ended in OverflowError, and a channel of the IMU topic whose schema is another type had its
messages decoded as Imu without a note.
"""
import numpy as np
import pytest

from trc_monitor.storage.mcap_scan import McapScanner
from trc_monitor.storage.reader import open_bag, read_streams
from trc_monitor.storage.records import IMU_TYPE, ODOM_TYPE, ReadReport

mcap_writer = pytest.importorskip('mcap.writer')
ts_module = pytest.importorskip('rosbags.typesys')
TS = ts_module.get_typestore(ts_module.Stores.ROS2_KILTED)


def imu_cdr(stamp_ns, z):
    t = TS.types
    msg = t[IMU_TYPE](
        header=t['std_msgs/msg/Header'](stamp=t['builtin_interfaces/msg/Time'](
            sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9), frame_id='imu'),
        orientation=t['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=np.zeros(9), angular_velocity=t['geometry_msgs/msg/Vector3'](
            x=0.0, y=0.0, z=0.0), angular_velocity_covariance=np.zeros(9),
        linear_acceleration=t['geometry_msgs/msg/Vector3'](x=0.0, y=0.0, z=z),
        linear_acceleration_covariance=np.zeros(9))
    return bytes(TS.serialize_cdr(msg, IMU_TYPE))


def odom_cdr(stamp_ns, x):
    t = TS.types
    vec = t['geometry_msgs/msg/Vector3']
    msg = t[ODOM_TYPE](
        header=t['std_msgs/msg/Header'](stamp=t['builtin_interfaces/msg/Time'](
            sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9), frame_id='odom'),
        child_frame_id='base_link',
        pose=t['geometry_msgs/msg/PoseWithCovariance'](pose=t['geometry_msgs/msg/Pose'](
            position=t['geometry_msgs/msg/Point'](x=x, y=0.0, z=0.0),
            orientation=t['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0)),
            covariance=np.zeros(36)),
        twist=t['geometry_msgs/msg/TwistWithCovariance'](twist=t['geometry_msgs/msg/Twist'](
            linear=vec(x=10.0, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=0.0)),
            covariance=np.zeros(36)))
    return bytes(TS.serialize_cdr(msg, ODOM_TYPE))


def write(path, messages, *, chunked):
    """``messages``: (channel key, log time, CDR); channels 'imu', 'odom' and 'odd' (an
    Odometry schema on the IMU's topic)."""
    with open(path, 'wb') as fh:
        w = mcap_writer.Writer(fh, use_chunking=chunked)
        w.start(profile='ros2')
        s_imu = w.register_schema(IMU_TYPE, 'ros2msg', b'')
        s_odom = w.register_schema(ODOM_TYPE, 'ros2msg', b'')
        ch = {'imu': w.register_channel('/imu/data', 'cdr', s_imu),
              'odom': w.register_channel('/odom', 'cdr', s_odom),
              'odd': w.register_channel('/imu/data', 'cdr', s_odom)}
        for key, log, data in messages:
            w.add_message(ch[key], log, data, log)
        w.finish()
    return path


@pytest.mark.parametrize('chunked', [False, True])
def test_a_log_time_of_2_63_or_more_is_read_as_int64_in_either_path(tmp_path, chunked):
    """The chunked path reads the log time as int64 (2^63 + 5 is -2^63 + 5 there); the
    unchunked one read it as uint64 and numpy refused it. Both now read the same value."""
    big = 2**63 + 5
    msgs = [('imu', 10**18 + k, imu_cdr(10**18 + k * 1_562_500, 9.8)) for k in range(4)]
    msgs.append(('imu', big, imu_cdr(10**18 + 4 * 1_562_500, 9.8)))
    path = write(tmp_path / 'x.mcap', msgs, chunked=chunked)
    blocks = list(McapScanner(path, ReadReport()).blocks({'/imu/data': 0}))
    logs = np.concatenate([b.log_ns for b in blocks]).tolist()
    assert logs == [10**18 + k for k in range(4)] + [big - 2**64]


def test_a_channel_of_the_imu_topic_with_another_schema_is_not_read_and_noted(tmp_path):
    imu = [('imu', 10**18 + k * 1_562_500, imu_cdr(10**18 + k * 1_562_500, 9.8))
           for k in range(640)]
    odd = [('odd', 10**18 + k * 20_000_000, odom_cdr(10**18 + k * 20_000_000, 1.0))
           for k in range(50)]
    odom = [('odom', 10**18 + k * 20_000_000, odom_cdr(10**18 + k * 20_000_000, 10.0 * k))
            for k in range(50)]
    path = write(tmp_path / 'x.mcap', sorted(imu + odd + odom, key=lambda m: m[1]),
                 chunked=True)
    rep = ReadReport()
    parts = list(read_streams(open_bag(path), '/imu/data', '/odom', report=rep))
    stamps = np.concatenate([p[0].stamp_ns for p in parts])
    assert stamps.size == 640                       # the Imu channel only, not 690
    assert stamps.tolist() == [10**18 + k * 1_562_500 for k in range(640)]
    notes = [p for p in rep.problems if 'channel 3' in p]
    assert len(notes) == 1 and f'has the schema {ODOM_TYPE!r}, not {IMU_TYPE}' in notes[0]


def test_a_recording_twice_in_file_order_is_fed_a_window_at_a_time(tmp_path, monkeypatch):
    """One file holding the same 48 s twice (a recorder restarted, files concatenated): the
    second copy's stamps and log times jump 48 s back. The slicer's pieces overlapped where
    the log time went back, so 27 584 samples reached the core for 15 360 in the file (3 jumps
    back counted for 1, with 12 s), and the replay fed the samples after the jump one at a time
    (each looked like a jump against the running maximum of the stamps before it): 21 066
    core calls. Now each sample is fed once, the jump is counted once, and the core is
    called 621 times (the slicer's pieces, 96 windows of 1 s hops and the jump's few)."""
    from trc_monitor.app import replay as replay_module
    from trc_monitor.monitor.config import build_config, make_store
    from trc_monitor.monitor.core import MonitorCore
    t0, n, m = 1_777_622_400 * 10**9, 640 * 48, 50 * 48
    one = sorted([('imu', t0 + k * 1_562_500, imu_cdr(t0 + k * 1_562_500, 9.8 + 0.3 * np.sin(
        2 * np.pi * 2 * k / 640))) for k in range(n)] + [
        ('odom', t0 + k * 20_000_000, odom_cdr(t0 + k * 20_000_000, 0.2 * k)) for k in range(m)],
        key=lambda r: (r[1], r[0] != 'imu'))
    path = write(tmp_path / 'twice.mcap', one + one, chunked=True)
    calls = []
    real = MonitorCore.push_imu
    monkeypatch.setattr(MonitorCore, 'push_imu',
                        lambda self, t, a: calls.append(len(t)) or real(self, t, a))
    cfg = build_config({'line': 'tehran_line1', 'vehicle': 'tehran_metro',
                        'start_chainage_m': 0.0, 'lateral_axis': 'none'})
    res = replay_module.replay(open_bag(path), cfg, make_store(cfg), imu_topic='/imu/data',
                               odom_topic='/odom')
    assert sum(calls) == 2 * n and res.counters['imu_samples'] == 2 * n
    assert res.counters['clock_jumps_back'] == 1
    assert len(calls) < 2000
