"""Bags: the bulk decoders against rosbags, both storages, replay, and damaged recordings."""
import shutil
from dataclasses import replace

import numpy as np
import pytest
from bag_data import T0, sine_recording
from hypothesis import given
from hypothesis import strategies as st

from trc_monitor.app.replay import replay, slices
from trc_monitor.base.errors import BagError
from trc_monitor.monitor.config import build_config, make_store
from trc_monitor.monitor.core import MonitorCore
from trc_monitor.storage.cdr import decode_imu_bulk, decode_odometry_bulk
from trc_monitor.storage.reader import choose_topic, open_bag, read_streams
from trc_monitor.storage.records import IMU_TYPE, ODOM_TYPE, ReadReport
from trc_monitor.storage.writer import write_recording

CUSTOM = {'trc_monitor.line': 'tehran_line1', 'trc_monitor.vehicle': 'tehran_metro',
          'trc_monitor.start_chainage_m': '0.0'}
ts_module = pytest.importorskip('rosbags.typesys')
TS = ts_module.get_typestore(ts_module.Stores.ROS2_KILTED)


def imu_msg(stamp_ns, acc, frame):
    t = TS.types
    return t[IMU_TYPE](
        header=t['std_msgs/msg/Header'](stamp=t['builtin_interfaces/msg/Time'](
            sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9), frame_id=frame),
        orientation=t['geometry_msgs/msg/Quaternion'](x=0.1, y=0.2, z=0.3, w=0.9),
        orientation_covariance=np.arange(9.0),
        angular_velocity=t['geometry_msgs/msg/Vector3'](x=7.0, y=8.0, z=9.0),
        angular_velocity_covariance=np.arange(9.0) + 10,
        linear_acceleration=t['geometry_msgs/msg/Vector3'](x=acc[0], y=acc[1], z=acc[2]),
        linear_acceleration_covariance=np.arange(9.0) + 20)


def odom_msg(stamp_ns, x, v, frame, child):
    t = TS.types
    vec = t['geometry_msgs/msg/Vector3']
    return t[ODOM_TYPE](
        header=t['std_msgs/msg/Header'](stamp=t['builtin_interfaces/msg/Time'](
            sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9), frame_id=frame),
        child_frame_id=child,
        pose=t['geometry_msgs/msg/PoseWithCovariance'](pose=t['geometry_msgs/msg/Pose'](
            position=t['geometry_msgs/msg/Point'](x=x, y=-1.0, z=-2.0),
            orientation=t['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0)),
            covariance=np.arange(36.0)),
        twist=t['geometry_msgs/msg/TwistWithCovariance'](twist=t['geometry_msgs/msg/Twist'](
            linear=vec(x=v, y=5.0, z=6.0), angular=vec(x=1.0, y=2.0, z=3.0)),
            covariance=np.arange(36.0)))


def pack(blobs):
    lens = np.array([len(b) for b in blobs], np.int64)
    offs = np.r_[0, np.cumsum(lens)[:-1]].astype(np.int64)
    return np.frombuffer(b''.join(blobs), np.uint8), offs, lens


frames = st.text(alphabet='abcdefgh_/0123456789', max_size=23)
doubles = st.floats(allow_nan=False, allow_infinity=False, width=64)


@given(st.lists(st.tuples(st.integers(0, 2**31 - 1), st.integers(0, 10**9 - 1), doubles,
                          doubles, doubles, frames), min_size=1, max_size=8), st.booleans())
def test_bulk_imu_equals_rosbags(items, little):
    """Every frame_id length (so every alignment) and both byte orders."""
    blobs = [bytes(TS.serialize_cdr(imu_msg(s * 10**9 + ns, (a, b, c), f), IMU_TYPE,
                                    little_endian=little)) for s, ns, a, b, c, f in items]
    stamp, acc, status = decode_imu_bulk(*pack(blobs))
    assert (status == 0).all()
    for k, blob in enumerate(blobs):
        m = TS.deserialize_cdr(blob, IMU_TYPE)
        assert stamp[k] == m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
        la = m.linear_acceleration
        assert acc[k].tolist() == [la.x, la.y, la.z]


@given(st.lists(st.tuples(st.integers(0, 2**31 - 1), doubles, doubles, frames, frames),
                min_size=1, max_size=6), st.booleans())
def test_bulk_odometry_equals_rosbags(items, little):
    blobs = [bytes(TS.serialize_cdr(odom_msg(10**9 * s + 17, x, v, f, c), ODOM_TYPE,
                                    little_endian=little)) for s, x, v, f, c in items]
    stamp, x, v, status = decode_odometry_bulk(*pack(blobs))
    assert (status == 0).all()
    for k, blob in enumerate(blobs):
        m = TS.deserialize_cdr(blob, ODOM_TYPE)
        assert stamp[k] == m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
        assert x[k] == m.pose.pose.position.x and v[k] == m.twist.twist.linear.x


def test_bulk_marks_short_and_foreign_messages():
    good = bytes(TS.serialize_cdr(imu_msg(T0, (1.0, 2.0, 3.0), 'imu'), IMU_TYPE))
    bad_enc = b'\x00\x03' + good[2:]
    stamp, acc, status = decode_imu_bulk(*pack([good, good[:100], bad_enc, good[:3]]))
    assert status.tolist() == [0, 1, 2, 1]
    assert acc[0].tolist() == [1.0, 2.0, 3.0] and np.isnan(acc[1:]).all()


def read_all(path, decoder='fast'):
    info = open_bag(path)
    rep = ReadReport()
    parts = list(read_streams(info, '/imu/data', '/odom', decoder=decoder, report=rep))
    imu = np.concatenate([p[0].stamp_ns for p in parts])
    acc = np.concatenate([p[0].accel_mps2 for p in parts])
    ox = np.concatenate([p[1].pose_x_m for p in parts])
    return imu, acc, ox, rep


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
@pytest.mark.parametrize('decoder', ['fast', 'rosbags'])
def test_round_trip_both_storages(tmp_path, storage, decoder):
    rec = sine_recording(4.0, custom=CUSTOM)
    write_recording(tmp_path / 'b', rec, storage=storage)
    info = open_bag(tmp_path / 'b')
    assert info.storage == storage and info.custom == CUSTOM
    assert {(t.name, t.msgtype, t.count) for t in info.topics} == {
        ('/imu/data', IMU_TYPE, rec.imu_stamp_ns.size), ('/odom', ODOM_TYPE, rec.pose_x_m.size)}
    imu, acc, ox, rep = read_all(tmp_path / 'b', decoder)
    assert np.array_equal(imu, rec.imu_stamp_ns) and np.array_equal(acc, rec.accel_mps2)
    assert np.array_equal(ox, rec.pose_x_m) and rep.problems == []


def mcap_library_file(path, rec, compression):
    """The same streams written by an independent writer: mcap_ros2, its own CDR encoder."""
    from mcap.writer import CompressionType
    from mcap_ros2.writer import Writer
    with path.open('wb') as fh:
        w = Writer(fh, chunk_size=20000, compression=getattr(CompressionType, compression))
        schema = w.register_msgdef(IMU_TYPE, TS.generate_msgdef(IMU_TYPE, ros_version=2)[0])
        oschema = w.register_msgdef(ODOM_TYPE, TS.generate_msgdef(ODOM_TYPE, ros_version=2)[0])
        for k, t in enumerate(rec.imu_stamp_ns.tolist()):
            a = rec.accel_mps2[k]
            w.write_message('/imu/data', schema, {
                'header': {'stamp': {'sec': t // 10**9, 'nanosec': t % 10**9},
                           'frame_id': 'imu_link'},
                'linear_acceleration': {'x': a[0], 'y': a[1], 'z': a[2]}}, log_time=t,
                publish_time=t)
        for k, t in enumerate(rec.odom_stamp_ns.tolist()):
            w.write_message('/odom', oschema, {
                'header': {'stamp': {'sec': t // 10**9, 'nanosec': t % 10**9}},
                'pose': {'pose': {'position': {'x': rec.pose_x_m[k]}}},
                'twist': {'twist': {'linear': {'x': rec.speed_mps[k]}}}}, log_time=t,
                publish_time=t)
        w.finish()
    return path


@pytest.mark.parametrize('compression', ['LZ4', 'NONE', 'ZSTD'])
def test_mcap_written_by_the_mcap_library(tmp_path, compression):
    """lz4, plain and zstd chunks with CRCs, and no metadata.yaml."""
    rec = sine_recording(2.0)
    path = mcap_library_file(tmp_path / 'x.mcap', rec, compression)
    imu, acc, ox, rep = read_all(path)
    assert np.array_equal(imu, rec.imu_stamp_ns) and np.array_equal(acc, rec.accel_mps2)
    assert np.array_equal(ox, rec.pose_x_m)
    assert rep.problems == [] and rep.chunks > 3


def run_replay(path, decoder='fast', slice_s=2.0, **over):
    info = open_bag(path)
    cfg = build_config({'line': 'tehran_line1', 'vehicle': 'tehran_metro',
                        'start_chainage_m': 0.0, 'lateral_axis': 'none', **over})
    return replay(info, cfg, make_store(cfg), imu_topic='/imu/data', odom_topic='/odom',
                  decoder=decoder, slice_s=slice_s)


def same(a, b):
    """Equal, or equal to 12 digits (another batching changes only floating-point sums)."""
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert (x is None and y is None) or x == pytest.approx(y, rel=1e-12)


def seg_values(res):
    return [(s.traverse.segment_id, s.traverse.wz, s.traverse.complete) for s in res.segments]


def test_replay_fast_equals_rosbags_and_any_slice(tmp_path):
    write_recording(tmp_path / 'b', sine_recording(13.0))     # 0 - 130 m at 10 m/s
    fast = run_replay(tmp_path / 'b')
    assert [s[0] for s in seg_values(fast)] == ['S01', 'S02', 'S03', 'S04']
    assert [s[2] for s in seg_values(fast)] == [False, True, True, False]
    assert seg_values(run_replay(tmp_path / 'b', 'rosbags')) == seg_values(fast)
    for other in (run_replay(tmp_path / 'b', slice_s=0.3), run_replay(tmp_path / 'b',
                                                                      slice_s=10.0)):
        # other cuts change only the order of floating-point sums
        assert [s[0::2] for s in seg_values(other)] == [s[0::2] for s in seg_values(fast)]
        same([s[1] for s in seg_values(other)], [s[1] for s in seg_values(fast)])
        same([w.vertical.wz for w in other.indices], [w.vertical.wz for w in fast.indices])


def test_replay_equals_the_node_feeding_order(tmp_path):
    """The live node's order: IMU in batches of 32, flushed at each odometry message."""
    rec = sine_recording(12.0)
    write_recording(tmp_path / 'b', rec)
    res = run_replay(tmp_path / 'b')
    cfg = build_config({'line': 'tehran_line1', 'vehicle': 'tehran_metro',
                        'start_chainage_m': 0.0, 'lateral_axis': 'none'})
    core = MonitorCore(cfg.settings, cfg.line, make_store(cfg))
    segs, idx = [], []
    events = sorted([(t, 1, k) for k, t in enumerate(rec.imu_stamp_ns.tolist())]
                    + [(t, 0, k) for k, t in enumerate(rec.odom_stamp_ns.tolist())],
                    key=lambda e: (e[0], -e[1]))
    batch = []

    def flush():
        if batch:
            out = core.push_imu([rec.imu_stamp_ns[k] for k in batch], rec.accel_mps2[batch])
            segs.extend(out.segments)
            idx.extend(out.indices)
            batch.clear()

    for t, kind, k in events:
        if kind == 1:
            batch.append(k)
            if len(batch) >= 32:
                flush()
        else:
            flush()
            out = core.push_odometry(t, speed_mps=rec.speed_mps[k], pose_x_m=rec.pose_x_m[k])
            segs.extend(out.segments)
    flush()
    out = core.finish()
    segs += out.segments
    idx += out.indices
    assert [s.traverse.segment_id for s in segs] == [s[0] for s in seg_values(res)]
    same([s.traverse.wz for s in segs], [s[1] for s in seg_values(res)])
    assert [(w.t_end_ns, w.segment_id) for w in idx] == [(w.t_end_ns, w.segment_id)
                                                         for w in res.indices]
    same([w.vertical.wz for w in idx], [w.vertical.wz for w in res.indices])
    same([w.chainage_m for w in idx], [w.chainage_m for w in res.indices])


def test_slices_are_consecutive_and_lose_nothing(tmp_path):
    write_recording(tmp_path / 'b', sine_recording(7.0))
    info = open_bag(tmp_path / 'b')
    rep = ReadReport()
    got = list(slices(read_streams(info, '/imu/data', '/odom', report=rep), int(0.7e9)))
    logs = np.concatenate([s[0].log_ns for s in got])
    assert logs.size == rep.messages['/imu/data'] and (np.diff(logs) > 0).all()
    for a, b in zip(got, got[1:]):
        if a[0].log_ns.size and b[0].log_ns.size:
            assert a[0].log_ns[-1] < b[0].log_ns[0]


# -- topics and damaged recordings -------------------------------------------------------------
def test_topic_choice_errors_list_the_topics(tmp_path):
    write_recording(tmp_path / 'b', sine_recording(1.0))
    info = open_bag(tmp_path / 'b')
    assert choose_topic(info, None, IMU_TYPE, 'IMU') == '/imu/data'
    with pytest.raises(BagError, match=r"no IMU topic '/imu/raw'.*/imu/data \(sensor_msgs"):
        choose_topic(info, '/imu/raw', IMU_TYPE, 'IMU')
    with pytest.raises(BagError, match="'/odom' is nav_msgs/msg/Odometry, not sensor_msgs"):
        choose_topic(info, '/odom', IMU_TYPE, 'IMU')
    with pytest.raises(BagError, match='no std_msgs/msg/String topic.*the bag has: /imu/data'):
        choose_topic(info, None, 'std_msgs/msg/String', 'text')


def test_truncated_mcap_reads_up_to_the_cut(tmp_path):
    write_recording(tmp_path / 'b', sine_recording(12.0))
    full = run_replay(tmp_path / 'b')
    f = next((tmp_path / 'b').glob('*.mcap'))
    data = f.read_bytes()
    f.write_bytes(data[:len(data) * 6 // 10])
    cut = run_replay(tmp_path / 'b')
    assert cut.report.stopped_at is not None and cut.report.stopped_at < len(data) * 6 // 10
    assert any('truncated' in p for p in cut.report.problems)
    n = cut.report.messages['/imu/data']
    assert 0 < n < full.report.messages['/imu/data']
    # what was read gives the same windows as the whole recording over the same span
    done = [w for w in cut.indices if w.vertical.valid]
    ref = {w.t_end_ns: w.vertical.wz for w in full.indices}
    assert done and all(ref[w.t_end_ns] == w.vertical.wz for w in done[:-1])


def test_corrupt_chunk_fails_its_crc_and_is_skipped(tmp_path):
    rec = sine_recording(6.0)
    path = mcap_library_file(tmp_path / 'x.mcap', rec, 'ZSTD')
    whole = read_all(path)
    data = bytearray(path.read_bytes())
    mid = len(data) // 2
    data[mid:mid + 16] = bytes(b ^ 0x5A for b in data[mid:mid + 16])
    path.write_bytes(bytes(data))
    imu, acc, _, rep = read_all(path)
    assert rep.skipped_chunks == 1 and 'skipped' in rep.problems[0]
    assert 0 < imu.size < whole[0].size
    kept = np.isin(whole[0], imu)                 # what was kept is exactly what was written
    assert np.array_equal(whole[1][kept], acc)


def test_corrupt_record_length_stops_with_the_place(tmp_path):
    write_recording(tmp_path / 'b', sine_recording(6.0))
    f = next((tmp_path / 'b').glob('*.mcap'))
    data = bytearray(f.read_bytes())
    pos = 8 + 9 + int.from_bytes(data[9:17], 'little')     # the second record's header
    data[pos + 1:pos + 9] = (2**62).to_bytes(8, 'little')
    f.write_bytes(bytes(data))
    info = open_bag(tmp_path / 'b')
    rep = ReadReport()
    list(read_streams(info, '/imu/data', '/odom', report=rep))
    assert rep.stopped_at == pos and f'corrupt at byte {pos}' in rep.problems[0]


def test_missing_metadata_reads_the_storage(tmp_path):
    write_recording(tmp_path / 'b', sine_recording(12.0))
    ref = run_replay(tmp_path / 'b')
    (tmp_path / 'b' / 'metadata.yaml').unlink()
    info = open_bag(tmp_path / 'b')
    assert not info.has_metadata and {t.name for t in info.topics} == {'/imu/data', '/odom'}
    res = run_replay(tmp_path / 'b')
    assert any('no metadata.yaml' in p for p in res.report.problems)
    assert seg_values(res) == seg_values(ref)
    with pytest.raises(BagError, match='needs metadata.yaml'):
        run_replay(tmp_path / 'b', 'rosbags')


def test_sqlite_bag_without_metadata_and_corrupt(tmp_path):
    write_recording(tmp_path / 'b', sine_recording(6.0), storage='sqlite3')
    (tmp_path / 'b' / 'metadata.yaml').unlink()
    db = next((tmp_path / 'b').glob('*.db3'))
    assert open_bag(db).topics[0].count == 6 * 640
    db.write_bytes(b'not a database' * 100)
    with pytest.raises(BagError, match='not a readable rosbag2 sqlite3 file'):
        open_bag(tmp_path / 'b')


def test_unknown_types_are_ignored_and_empty_topics_reported(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_types_from_msg
    ts = ts_module.get_typestore(ts_module.Stores.ROS2_KILTED)
    ts.register(get_types_from_msg('float64 value\nstring note', 'acme_msgs/msg/Thing'))
    rec = sine_recording(8.0)
    out = tmp_path / 'b'
    with Writer(out, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        ci = w.add_connection('/imu/data', IMU_TYPE, typestore=ts)
        w.add_connection('/odom', ODOM_TYPE, typestore=ts)
        cx = w.add_connection('/acme/thing', 'acme_msgs/msg/Thing', typestore=ts)
        thing = ts.types['acme_msgs/msg/Thing'](value=1.5, note='x')
        for k, t in enumerate(rec.imu_stamp_ns.tolist()):
            w.write(ci, t, TS.serialize_cdr(imu_msg(t, rec.accel_mps2[k], 'imu'), IMU_TYPE))
            if k % 100 == 0:
                w.write(cx, t, ts.serialize_cdr(thing, 'acme_msgs/msg/Thing'))
    res = run_replay(out)
    assert res.report.messages['/imu/data'] == rec.imu_stamp_ns.size
    assert any("odometry topic '/odom' has no readable messages" in p
               for p in res.report.problems)
    assert res.segments == [] and res.indices       # windows without a place, no segments
    empty = tmp_path / 'e'
    with Writer(empty, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        w.add_connection('/imu/data', IMU_TYPE, typestore=ts)
        w.add_connection('/odom', ODOM_TYPE, typestore=ts)
    with pytest.raises(BagError, match="IMU topic '/imu/data' has no readable messages"):
        run_replay(empty)


def test_backwards_and_duplicate_stamps_are_counted(tmp_path):
    rec = sine_recording(8.0)
    st_ns = rec.imu_stamp_ns.copy()
    st_ns[1000:1010] = st_ns[1000]             # nine duplicates
    st_ns[2000] = st_ns[1500] + 1              # one stamp going back 0.78 s: an outlier
    st_ns[3000] = st_ns[2999] - 7_000_000      # 7 ms back: late (reorder_s 5 ms), regular
    write_recording(tmp_path / 'b', replace(rec, imu_stamp_ns=st_ns,
                                            imu_log_ns=rec.imu_stamp_ns))
    res = run_replay(tmp_path / 'b')
    assert res.counters['duplicate_samples'] == 9 and res.counters['late_samples'] == 1
    assert res.counters['outlier_stamps'] == 1
    assert any('time going backwards' in p for p in res.report.problems)
    assert any('repeated stamp' in p for p in res.report.problems)
    assert any('outlier stamp' in p for p in res.report.problems)


def test_one_future_stamp_in_a_bag_does_not_blind_the_replay(tmp_path):
    # the issue: one Imu stamped +3e8 s, logged in arrival order, left 2 of 8 windows
    rec = sine_recording(12.0, custom={'trc_monitor.line': 'tehran_line1',
                                       'trc_monitor.start_chainage_m': '0.0'})
    st_ns = rec.imu_stamp_ns.copy()
    st_ns[3000] += 300_000_000 * 1_000_000_000
    write_recording(tmp_path / 'b', replace(rec, imu_stamp_ns=st_ns,
                                            imu_log_ns=rec.imu_stamp_ns))
    res = run_replay(tmp_path / 'b')
    # the same bag without that sample (its value is lost with its stamp)
    keep = np.arange(st_ns.size) != 3000
    clean = run_replay(write_recording(tmp_path / 'c', replace(
        rec, imu_stamp_ns=rec.imu_stamp_ns[keep], accel_mps2=rec.accel_mps2[keep])))
    assert res.counters['outlier_stamps'] == 1 and res.counters['late_samples'] == 0
    # 12 s at 5 s windows every 1 s: floor((12 - 5) / 1) + 1 = 8 windows, as without the glitch
    assert len(res.indices) == len(clean.indices) == 8
    assert [w.vertical.wz for w in res.indices] == [w.vertical.wz for w in clean.indices]


def test_open_bag_errors(tmp_path):
    with pytest.raises(BagError, match='no such bag'):
        open_bag(tmp_path / 'nothing')
    (tmp_path / 'empty').mkdir()
    with pytest.raises(BagError, match='no metadata.yaml and no .mcap or .db3'):
        open_bag(tmp_path / 'empty')
    (tmp_path / 'f.txt').write_text('x')
    with pytest.raises(BagError, match='not a bag file'):
        open_bag(tmp_path / 'f.txt')
    write_recording(tmp_path / 'b', sine_recording(1.0))
    shutil.copy(next((tmp_path / 'b').glob('*.mcap')), tmp_path / 'one.mcap')
    assert open_bag(tmp_path / 'one.mcap').storage == 'mcap'
    (tmp_path / 'bad.mcap').write_bytes(b'hello world')
    with pytest.raises(BagError, match='not an MCAP file'):
        open_bag(tmp_path / 'bad.mcap')
    with pytest.raises(BagError, match='exists'):
        write_recording(tmp_path / 'b', sine_recording(1.0))
    with pytest.raises(BagError, match='cannot write the bag'):
        write_recording(tmp_path / 'f.txt' / 'bag', sine_recording(1.0))


def test_sqlite_rows_out_of_time_order_are_read_in_time_order(tmp_path):
    """rosbag2 plays sqlite3 bags by timestamp: rows stored out of order are read in order."""
    import sqlite3
    rec = sine_recording(3.0)
    write_recording(tmp_path / 'b', rec, storage='sqlite3')
    db = next((tmp_path / 'b').glob('*.db3'))
    con = sqlite3.connect(db)
    (a, ta), (b, tb) = con.execute('SELECT id, timestamp FROM messages WHERE id IN (50, 51) '
                                   'ORDER BY id').fetchall()
    con.execute('UPDATE messages SET timestamp = ? WHERE id = ?', (tb, a))
    con.execute('UPDATE messages SET timestamp = ? WHERE id = ?', (ta, b))
    con.commit()
    con.close()
    info = open_bag(tmp_path / 'b')
    rep = ReadReport()
    logs = np.concatenate([i.log_ns for i, _ in read_streams(info, '/imu/data', '/odom',
                                                               report=rep)])
    assert rep.log_backwards == {} and (np.diff(logs) >= 0).all()
    assert logs.size == rec.imu_stamp_ns.size


def test_playback_clock_scales_the_recorded_pace():
    from trc_monitor.storage.playback import PlaybackClock, parse_topics
    c = PlaybackClock(first_log_ns=T0, start_ns=5_000, rate=2.0)
    assert c.due_ns(T0) == 5_000 and c.due_ns(T0 + 10**9) == 5_000 + 5 * 10**8
    assert c.bag_time_ns(5_000 + 5 * 10**8) == T0 + 10**9       # /clock runs at 2x
    for t in (T0, T0 + 123_456_789, T0 + 7 * 10**9):
        assert abs(c.bag_time_ns(c.due_ns(t)) - t) <= 1            # rounded to whole ns
    with pytest.raises(ValueError, match='rate'):
        PlaybackClock(first_log_ns=0, start_ns=0, rate=0.0)
    assert parse_topics(['/a,/b', '/c']) == ('/a', '/b', '/c')
    with pytest.raises(ValueError, match="'imu' is not an absolute topic name"):
        parse_topics(['imu'])


def test_mcap_topics_from_the_summary_or_a_full_scan(tmp_path):
    """A channel first used late (odometry written after every Imu message) is still found:
    with its count from the summary, or by walking the records of a file cut short."""
    rec = sine_recording(2.0)
    path = mcap_library_file(tmp_path / 'x.mcap', rec, 'ZSTD')
    info = open_bag(path)
    assert {(t.name, t.count) for t in info.topics} == {('/imu/data', 1280), ('/odom', 100)}
    data = path.read_bytes()
    path.write_bytes(data[:len(data) - 200])           # the summary and footer are gone
    info = open_bag(path)
    assert {(t.name, t.msgtype, t.count) for t in info.topics} == {
        ('/imu/data', IMU_TYPE, None), ('/odom', ODOM_TYPE, None)}


def test_a_long_hole_in_the_recording_is_crossed_at_once(tmp_path):
    rec = sine_recording(4.0)
    later = rec.imu_stamp_ns >= T0 + 2 * 10**9
    jump = 10**16                                   # 116 days of nothing
    st = np.where(later, rec.imu_stamp_ns + jump, rec.imu_stamp_ns)
    ot = np.where(rec.odom_stamp_ns >= T0 + 2 * 10**9, rec.odom_stamp_ns + jump,
                  rec.odom_stamp_ns)
    write_recording(tmp_path / 'b', replace(rec, imu_stamp_ns=st, odom_stamp_ns=ot))
    info = open_bag(tmp_path / 'b')
    got = list(slices(read_streams(info, '/imu/data', '/odom', report=ReadReport()),
                      int(8e9)))
    assert len(got) <= 3 and sum(s[0].log_ns.size for s in got) == st.size


@pytest.mark.parametrize('mode', ['MESSAGE', 'FILE'])
def test_per_message_and_whole_file_compression_use_the_general_path(tmp_path, mode):
    from rosbags.rosbag2 import Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
    rec = sine_recording(2.0)
    out = tmp_path / 'b'
    w = Writer(out, version=9)
    w.set_compression(getattr(CompressionMode, mode), CompressionFormat.ZSTD)
    with w:
        ci = w.add_connection('/imu/data', IMU_TYPE, typestore=TS)
        co = w.add_connection('/odom', ODOM_TYPE, typestore=TS)
        for k, t in enumerate(rec.imu_stamp_ns.tolist()):
            w.write(ci, t, TS.serialize_cdr(imu_msg(t, rec.accel_mps2[k], 'imu'), IMU_TYPE))
        for k, t in enumerate(rec.odom_stamp_ns.tolist()):
            w.write(co, t, TS.serialize_cdr(odom_msg(t, rec.pose_x_m[k], rec.speed_mps[k], 'odom',
                                                     'base'), ODOM_TYPE))
    imu, acc, ox, rep = read_all(out)
    assert any('general (rosbags) decoder' in p for p in rep.problems)
    assert np.array_equal(imu, rec.imu_stamp_ns) and np.array_equal(acc, rec.accel_mps2)
    assert np.array_equal(ox, rec.pose_x_m)
