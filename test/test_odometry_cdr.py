"""The one-message Odometry decoder (the live node's raw subscription) against rclpy's own
serializer, and against the bulk decoder on every truncation of a message."""
import numpy as np
import pytest

from trc_monitor.base.errors import InputError
from trc_monitor.storage.cdr import OK, decode_odometry, decode_odometry_bulk

rclpy_ser = pytest.importorskip('rclpy.serialization')
from nav_msgs.msg import Odometry  # noqa: E402


def odometry(frame, child):
    m = Odometry()
    m.header.frame_id, m.child_frame_id = frame, child
    m.header.stamp.sec, m.header.stamp.nanosec = 1_700_000_123, 999_999_999
    m.pose.pose.position.x, m.pose.pose.position.y = 1234.5, -7.0
    m.twist.twist.linear.x, m.twist.twist.linear.y = -12.25, 3.0   # neighbours that must not leak
    m.pose.covariance[0] = m.twist.covariance[35] = 99.0
    return bytes(rclpy_ser.serialize_message(m))


@pytest.mark.parametrize('frame', ['', 'a', 'odom', 'x' * 7, 'x' * 8, 'é'])
@pytest.mark.parametrize('child', ['', 'base_link', 'y' * 4])
def test_decode_matches_the_serializer(frame, child):
    assert decode_odometry(odometry(frame, child)) == (1_700_000_123_999_999_999, 1234.5, -12.25)


def test_every_cut_is_refused_where_the_bulk_decoder_refuses_it():
    """A message cut at any length: the one-message decoder raises exactly where the bulk
    decoder of the bag reader gives a status other than OK, and agrees with it elsewhere."""
    full = odometry('odom', 'base_link')
    for n in range(len(full) + 1):
        buf = full[:n]
        arr = np.frombuffer(buf + bytes(8), np.uint8)     # the bulk reader's buffer holds more
        t, x, v, status = decode_odometry_bulk(arr, np.array([0]), np.array([n]))
        if status[0] == OK:
            assert decode_odometry(buf) == (int(t[0]), float(x[0]), float(v[0])), n
        else:
            with pytest.raises(InputError, match=f'Odometry CDR of {n} bytes'):
                decode_odometry(buf)


@pytest.mark.parametrize(('buf', 'match'), [
    (b'\x00', 'Odometry CDR of 1 bytes is shorter than its header'),
    (b'\x00\x07\x00\x00' + bytes(800), 'Odometry CDR encapsulation 0007 is not plain CDR'),
    (b'\x00\x01\x00\x00' + bytes(14), 'ends before child_frame_id'),
    (b'\x00\x01\x00\x00' + bytes(100), 'ends before its doubles end'),
])
def test_bad_buffers_are_named(buf, match):
    with pytest.raises(InputError, match=match):
        decode_odometry(buf)
