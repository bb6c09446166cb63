"""The fast reading paths against slow references, and hostile input through them.

* The bulk CDR decoders (one gather for a message's header, one for its accelerations) against
  a per-message ``struct`` decoder written here from the message definitions, on buffers that
  mix whole messages of every alignment and both byte orders with cut, foreign and random ones
  at odd offsets.
* MCAP chunks read through their message index (one gather of every record header) against
  the record walk of the same chunks (the index records made unknown, so every chunk is walked),
  on files of the independent ``mcap`` writer with frame ids of every length.
* Chunks read into reused buffers against fresh ones, and damage inside a chunk or a file that
  ends early: a noted problem, what was read exact, no exception.
"""
import io
import struct

import numpy as np
import pytest
from bag_data import sine_recording
from hypothesis import given
from hypothesis import strategies as st
from test_bags import odom_msg
from test_mcap_index import records

from trc_monitor.storage.cdr import decode_imu_bulk, decode_odometry_bulk
from trc_monitor.storage.mcap_scan import MESSAGE, McapScanner
from trc_monitor.storage.reader import open_bag, read_streams
from trc_monitor.storage.records import IMU_TYPE, ODOM_TYPE, ReadReport

ts_module = pytest.importorskip('rosbags.typesys')
TS = ts_module.get_typestore(ts_module.Stores.ROS2_KILTED)
OK, SHORT, FOREIGN = 0, 1, 2
WANT = {'/imu/data': 0, '/odom': 1}


# -- the reference: one message at a time, from the message definitions ----------------------
def _after_string(b, bo, p):
    """Position (from the data start) after a CDR string whose uint32 length is at ``p``."""
    (n,) = struct.unpack_from(bo + 'I', b, 4 + p)
    return p + 4 + n


def _align(p, k):
    return -(-p // k) * k


def reference_imu(b):
    """(status, stamp, (ax, ay, az)) of one serialized sensor_msgs/Imu."""
    if len(b) < 16:
        return SHORT, None, None
    if b[0] != 0 or b[1] not in (0, 1):
        return FOREIGN, None, None
    bo = '<' if b[1] == 1 else '>'
    sec, nsec = struct.unpack_from(bo + 'iI', b, 4)
    p = _align(_after_string(b, bo, 8), 8)             # header.frame_id, then float64s
    # orientation 4, its covariance 9, angular_velocity 3, its covariance 9, then
    # linear_acceleration 3 and its covariance 9: 37 doubles, all of which must be there
    if 4 + p + 37 * 8 > len(b):
        return SHORT, None, None
    return OK, sec * 10**9 + nsec, struct.unpack_from(bo + '3d', b, 4 + p + 25 * 8)


def reference_odometry(b):
    """(status, stamp, pose.position.x, twist.linear.x) of one serialized nav_msgs/Odometry."""
    if len(b) < 16:
        return SHORT, None, None, None
    if b[0] != 0 or b[1] not in (0, 1):
        return FOREIGN, None, None, None
    bo = '<' if b[1] == 1 else '>'
    sec, nsec = struct.unpack_from(bo + 'iI', b, 4)
    p = _align(_after_string(b, bo, 8), 4)             # child_frame_id's length
    if 4 + p + 4 > len(b):
        return SHORT, None, None, None
    p = _align(_after_string(b, bo, p), 8)
    # pose: position 3, orientation 4, covariance 36; twist: linear 3, angular 3, covariance 36
    if 4 + p + 85 * 8 > len(b):
        return SHORT, None, None, None
    (x,) = struct.unpack_from(bo + 'd', b, 4 + p)
    (v,) = struct.unpack_from(bo + 'd', b, 4 + p + 43 * 8)
    return OK, sec * 10**9 + nsec, x, v


# -- hostile buffers ---------------------------------------------------------------------------
def imu_blob(stamp, acc, frame, little):
    t = TS.types
    vec = t['geometry_msgs/msg/Vector3']
    msg = t[IMU_TYPE](
        header=t['std_msgs/msg/Header'](stamp=t['builtin_interfaces/msg/Time'](
            sec=stamp // 10**9, nanosec=stamp % 10**9), frame_id=frame),
        orientation=t['geometry_msgs/msg/Quaternion'](x=0.1, y=0.2, z=0.3, w=0.9),
        orientation_covariance=np.arange(9.0), angular_velocity=vec(x=7.0, y=8.0, z=9.0),
        angular_velocity_covariance=np.arange(9.0) + 10,
        linear_acceleration=vec(x=acc[0], y=acc[1], z=acc[2]),
        linear_acceleration_covariance=np.arange(9.0) + 20)
    return bytes(TS.serialize_cdr(msg, IMU_TYPE, little_endian=little))


def odom_blob(stamp, x, v, frame, child, little):
    return bytes(TS.serialize_cdr(odom_msg(stamp, x, v, frame, child), ODOM_TYPE,
                                  little_endian=little))


def spoil(blob, how, data):
    """A whole message, or one cut, of another encapsulation, or with a hostile frame length."""
    if how == 'cut':
        return blob[:data.draw(st.integers(0, len(blob) - 1))]
    if how == 'foreign':
        b = bytearray(blob)
        b[data.draw(st.integers(0, 1))] = data.draw(st.integers(2, 255))
        return bytes(b)
    if how == 'frame length':                 # the frame_id length set to anything at all
        b = bytearray(blob)
        b[12:16] = struct.pack('<I', data.draw(st.integers(0, 2**32 - 1)))
        return bytes(b)
    if how == 'random':
        return data.draw(st.binary(max_size=800))
    return blob


def lay_out(blobs, data):
    """The blobs in one buffer at odd offsets (random padding), listed in a random order."""
    parts, offs = [], []
    p = 0
    for b in blobs:
        pad = data.draw(st.binary(max_size=9))
        parts += [pad, b]
        offs.append(p + len(pad))
        p += len(pad) + len(b)
    buf = np.frombuffer(b''.join(parts) + data.draw(st.binary(max_size=5)), np.uint8)
    order = data.draw(st.permutations(range(len(blobs))))
    return (buf, np.array(offs, np.int64)[order], np.array([len(b) for b in blobs],
                                                              np.int64)[order], order)


frames = st.text(alphabet='abcdefgh_/0123456789', max_size=23)
doubles = st.floats(allow_nan=False, width=64)
HOW = st.sampled_from(['whole', 'whole', 'whole', 'cut', 'foreign', 'frame length', 'random'])


def bits(x):
    return struct.pack('<d', x)


@given(st.data(), st.lists(st.tuples(st.integers(0, 2**31 - 1), st.integers(0, 10**9 - 1),
                                     doubles, doubles, doubles, frames, st.booleans(), HOW),
                           min_size=1, max_size=12))
def test_bulk_imu_equals_the_per_message_reference_on_hostile_buffers(data, items):
    blobs = [spoil(imu_blob(s * 10**9 + ns, (a, b, c), f, le), how, data)
             for s, ns, a, b, c, f, le, how in items]
    buf, offs, lens, order = lay_out(blobs, data)
    stamp, acc, status = decode_imu_bulk(buf, offs, lens)
    for k, j in enumerate(order):
        code, t, a = reference_imu(blobs[j])
        assert status[k] == code
        if code == OK:
            assert stamp[k] == t and [bits(x) for x in acc[k]] == [bits(x) for x in a]
        else:
            assert stamp[k] == 0 and np.isnan(acc[k]).all()


@given(st.data(), st.lists(st.tuples(st.integers(0, 2**31 - 1), doubles, doubles, frames,
                                     frames, st.booleans(), HOW), min_size=1, max_size=10))
def test_bulk_odometry_equals_the_per_message_reference_on_hostile_buffers(data, items):
    blobs = [spoil(odom_blob(s * 10**9 + 17, x, v, f, c, le), how, data)
             for s, x, v, f, c, le, how in items]
    buf, offs, lens, order = lay_out(blobs, data)
    stamp, x, v, status = decode_odometry_bulk(buf, offs, lens)
    for k, j in enumerate(order):
        code, t, rx, rv = reference_odometry(blobs[j])
        assert status[k] == code
        if code == OK:
            assert stamp[k] == t and bits(x[k]) == bits(rx) and bits(v[k]) == bits(rv)
        else:
            assert stamp[k] == 0 and np.isnan(x[k]) and np.isnan(v[k])


def test_an_empty_block_decodes_to_empty_arrays():
    buf, none = np.zeros(8, np.uint8), np.zeros(0, np.int64)
    stamp, acc, status = decode_imu_bulk(buf, none, none)
    assert stamp.shape == (0,) and acc.shape == (0, 3) and status.shape == (0,)
    stamp, x, v, status = decode_odometry_bulk(buf, none, none)
    assert stamp.shape == x.shape == v.shape == status.shape == (0,)


# -- MCAP: the index path against the record walk --------------------------------------------
def test_the_message_record_layout_is_the_specification():
    """opcode u8, length u64, channel_id u16, sequence u32, log_time u64, publish_time u64."""
    assert MESSAGE.itemsize == 1 + 8 + 2 + 4 + 8 + 8
    assert [MESSAGE.fields[n][1] for n in MESSAGE.names] == [0, 1, 9, 11, 15, 23]


def library_mcap(path, rec, compression='NONE', chunk_size=3000, seed=5, crcs=True):
    """``rec`` written by the independent mcap writer, frame ids of random lengths (so message
    lengths and alignments of every kind) and an unwanted topic in between."""
    from mcap.writer import CompressionType
    from mcap_ros2.writer import Writer
    rng = np.random.default_rng(seed)
    with path.open('wb') as fh:
        w = Writer(fh, chunk_size=chunk_size, compression=getattr(CompressionType, compression),
                   enable_crcs=crcs)
        imu = w.register_msgdef(IMU_TYPE, TS.generate_msgdef(IMU_TYPE, ros_version=2)[0])
        odo = w.register_msgdef(ODOM_TYPE, TS.generate_msgdef(ODOM_TYPE, ros_version=2)[0])
        items = sorted([(t, 0, k) for k, t in enumerate(rec.imu_stamp_ns.tolist())]
                       + [(t, 1, k) for k, t in enumerate(rec.odom_stamp_ns.tolist())])
        for t, s, k in items:
            frame = 'f' * int(rng.integers(0, 20))
            head = {'stamp': {'sec': t // 10**9, 'nanosec': t % 10**9}, 'frame_id': frame}
            if s == 0:
                a = rec.accel_mps2[k]
                w.write_message('/imu/data', imu, {'header': head, 'linear_acceleration': {
                    'x': a[0], 'y': a[1], 'z': a[2]}}, log_time=t, publish_time=t)
                if k % 7 == 0:
                    w.write_message('/imu/other', imu, {'header': head}, log_time=t,
                                    publish_time=t)
            else:
                w.write_message('/odom', odo, {
                    'header': head, 'child_frame_id': frame[:int(rng.integers(0, 9))],
                    'pose': {'pose': {'position': {'x': rec.pose_x_m[k]}}},
                    'twist': {'twist': {'linear': {'x': rec.speed_mps[k]}}}}, log_time=t,
                    publish_time=t)
        w.finish()
    return path


def top_records(data):
    """(opcode, start, length) of the top-level records after the magic."""
    return records(data)


def unindexed(data):
    """The file with its MessageIndex records turned into records of an unknown opcode."""
    b = bytearray(data)
    for op, p, _n in top_records(data):
        if op == 0x07:
            b[p] = 0x80
    return bytes(b)


def scan_blocks(path, reuse=False):
    rep = ReadReport()
    scan = McapScanner(path, rep)
    out = [(b.stream.copy(), b.log_ns.copy(), b.offsets.copy(), b.lengths.copy(),
            b.buf.tobytes()) for b in scan.blocks(WANT, reuse=reuse)]
    return scan, rep, out


@pytest.mark.parametrize('compression', ['NONE', 'ZSTD', 'LZ4'])
def test_indexed_chunks_equal_the_record_walk(tmp_path, compression):
    path = library_mcap(tmp_path / 'a.mcap', sine_recording(3.0), compression)
    scan, rep, indexed = scan_blocks(path)
    assert scan.walked == 0 and rep.problems == [] and len(indexed) > 10
    other = tmp_path / 'b.mcap'
    other.write_bytes(unindexed(path.read_bytes()))
    wscan, wrep, walked = scan_blocks(other)
    assert wscan.walked == len(walked) == len(indexed) and wrep.problems == []
    for a, b in zip(indexed, walked):
        for x, y in zip(a, b):
            assert np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y
    assert sum(a[0].size for a in indexed) == 3 * 640 + 3 * 50      # /imu/other left out


@pytest.mark.parametrize('compression', ['NONE', 'ZSTD'])
def test_reused_chunk_buffers_give_what_fresh_ones_give(tmp_path, compression):
    path = library_mcap(tmp_path / 'a.mcap', sine_recording(2.0), compression)
    _scan, _rep, fresh = scan_blocks(path)
    _scan, _rep, reused = scan_blocks(path, reuse=True)       # copied before the next chunk
    assert len(fresh) == len(reused) > 5
    for a, b in zip(fresh, reused):
        for x, y in zip(a, b):
            assert np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y


def decoded(path):
    rep = ReadReport()
    parts = list(read_streams(open_bag(path), '/imu/data', '/odom', report=rep))
    return (np.concatenate([p[0].stamp_ns for p in parts]),
            np.concatenate([p[0].accel_mps2 for p in parts]), rep)


def message_records(data):
    """Starts of the Message records inside the plain chunks."""
    out = []
    for op, p, _n in top_records(data):
        if op != 0x06:
            continue
        c = p + 9
        (klen,) = struct.unpack_from('<I', data, c + 28)
        q = c + 32 + klen + 8
        (size,) = struct.unpack_from('<Q', data, c + 16)
        end = q + size
        while q + 9 <= end:
            (m,) = struct.unpack_from('<Q', data, q + 1)
            if data[q] == 0x05:
                out.append(q)
            q += 9 + m
    return out


@pytest.mark.parametrize('how', ['longer', 'shorter', 'huge', 'negative', 'channel', 'opcode',
                                 'sequence'])
def test_damage_inside_a_plain_chunk_is_noted_and_the_rest_is_exact(tmp_path, how):
    rec = sine_recording(3.0)
    path = library_mcap(tmp_path / 'a.mcap', rec, crcs=False)     # no CRC to catch it first
    data = bytearray(path.read_bytes())
    q = message_records(data)[40]                 # a message record inside some chunk
    (n,) = struct.unpack_from('<Q', data, q + 1)
    if how == 'longer':
        struct.pack_into('<Q', data, q + 1, n + 3)
    elif how == 'shorter':
        struct.pack_into('<Q', data, q + 1, n - 5)
    elif how == 'huge':
        struct.pack_into('<Q', data, q + 1, 2**63 - 1)
    elif how == 'negative':                       # as a signed length: -2
        struct.pack_into('<Q', data, q + 1, 2**64 - 2)
    elif how == 'channel':
        data[q + 9] ^= 0x40
    elif how == 'opcode':
        data[q] = 0x7F
    else:                                         # a field the reader does not use
        data[q + 11] ^= 0xFF
    path.write_bytes(bytes(data))
    stamps, acc, rep = decoded(path)
    if how == 'sequence':
        assert rep.problems == [] and np.array_equal(stamps, rec.imu_stamp_ns)
        return
    assert rep.problems and all(isinstance(p, str) for p in rep.problems)
    # every Imu message read is one that was written, once, with its own values
    assert 0 < stamps.size <= rec.imu_stamp_ns.size and np.isin(stamps, rec.imu_stamp_ns).all()
    assert np.unique(stamps).size == stamps.size
    assert np.array_equal(rec.accel_mps2[np.searchsorted(rec.imu_stamp_ns, stamps)], acc)


def test_a_file_that_ends_while_it_is_read_is_noted(tmp_path):
    """The file is shorter than its size said when opened (it shrank): the chunk read short
    is skipped with a problem, and reading stops at the end found."""
    path = library_mcap(tmp_path / 'a.mcap', sine_recording(2.0), chunk_size=20000)
    data = path.read_bytes()
    chunk = next(p for op, p, n in top_records(data) if op == 0x06)
    cut = chunk + 9 + 5000                       # inside the first chunk's content
    for reuse in (False, True):
        rep = ReadReport()
        scan = McapScanner(path, rep)
        fh = io.BufferedReader(io.BytesIO(data[8:cut]))
        blocks = list(scan._records(fh, WANT, reuse))
        assert blocks == [] and rep.skipped_chunks == 1 and len(rep.problems) == 2
        assert any('without a footer' in p for p in rep.problems)
        assert any(f'chunk at byte {chunk}' in p and 'skipped' in p for p in rep.problems)


def imu_only_mcap(path, rec):
    """Only the Imu topic: one MessageIndex record per chunk."""
    from mcap.writer import CompressionType
    from mcap_ros2.writer import Writer
    with path.open('wb') as fh:
        w = Writer(fh, chunk_size=4000, compression=CompressionType.NONE)
        imu = w.register_msgdef(IMU_TYPE, TS.generate_msgdef(IMU_TYPE, ros_version=2)[0])
        for k, t in enumerate(rec.imu_stamp_ns.tolist()):
            a = rec.accel_mps2[k]
            w.write_message('/imu/data', imu, {
                'header': {'stamp': {'sec': t // 10**9, 'nanosec': t % 10**9}},
                'linear_acceleration': {'x': a[0], 'y': a[1], 'z': a[2]}}, log_time=t,
                publish_time=t)
        w.finish()
    return path


@pytest.mark.parametrize('topics', ['imu only', 'several'])
def test_index_entries_in_log_time_order_are_read_in_file_order(tmp_path, topics):
    """A MessageIndex lists (log time, offset) by log time, which need not be file order: two
    entries of one channel swapped (as for two messages logged out of order) change nothing,
    whether the chunk has one channel or several."""
    rec = sine_recording(2.0)
    path = (imu_only_mcap(tmp_path / 'a.mcap', rec) if topics == 'imu only'
            else library_mcap(tmp_path / 'a.mcap', rec))
    _scan, _rep, before = scan_blocks(path)
    data = bytearray(path.read_bytes())
    op, p, n = next(r for r in top_records(data) if r[0] == 0x07
                    and struct.unpack_from('<I', data, r[1] + 9 + 2)[0] >= 32)
    c = p + 9 + 6                                    # the first two (time, offset) entries
    data[c:c + 32] = data[c + 16:c + 32] + data[c:c + 16]
    path.write_bytes(bytes(data))
    scan, rep, after = scan_blocks(path)
    assert scan.walked == 0 and rep.problems == [] and len(after) == len(before) > 3
    for a, b in zip(before, after):
        for x, y in zip(a, b):
            assert np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y
