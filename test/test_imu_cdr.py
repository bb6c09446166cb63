"""The Imu CDR decoder against rclpy's own serializer, for every frame_id padding case."""
import pytest

from trc_monitor.base.errors import InputError
from trc_monitor.storage.cdr import decode_imu

rclpy_ser = pytest.importorskip('rclpy.serialization')
from sensor_msgs.msg import Imu  # noqa: E402


@pytest.mark.parametrize('frame', ['', 'a', 'imu', 'x' * 7, 'x' * 8, 'carbody_imu_link', 'é'])
def test_decode_matches_the_serializer(frame):
    m = Imu()
    m.header.frame_id = frame
    m.header.stamp.sec, m.header.stamp.nanosec = 1_700_000_123, 999_999_999
    m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = 0.125, -3.5, 9.81
    m.angular_velocity.z = 42.0            # a neighbour that must not leak in
    m.linear_acceleration_covariance[0] = 7.0
    t_ns, ax, ay, az, f = decode_imu(rclpy_ser.serialize_message(m))
    assert (t_ns, ax, ay, az, f) == (1_700_000_123_999_999_999, 0.125, -3.5, 9.81, frame)


@pytest.mark.parametrize(('buf', 'match'), [
    (b'\x00', 'shorter than its header'),
    (b'\x00\x07\x00\x00' + bytes(300), 'not plain CDR'),
    (b'\x00\x01\x00\x00' + bytes(20), 'ends before linear_acceleration'),
])
def test_bad_buffers_are_named(buf, match):
    with pytest.raises(InputError, match=match):
        decode_imu(buf)
