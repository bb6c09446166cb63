"""sensor_msgs/Imu straight from its CDR bytes, without building a message object.

The layout after the 4-byte encapsulation header (XCDR1, plain CDR; alignment counted from the
first byte after the header):

====================  ===========================================
offset                field
====================  ===========================================
0                     header.stamp.sec (int32), nanosec (uint32)
8                     header.frame_id: uint32 length L (with NUL), L bytes
align 8 after that    orientation (4 float64)
+32                   orientation_covariance (9 float64)
+104                  angular_velocity (3 float64)
+128                  angular_velocity_covariance (9 float64)
+200                  linear_acceleration (3 float64)
+224                  linear_acceleration_covariance (9 float64)
====================  ===========================================

Only the frame_id string moves the doubles, so one message is decoded with two unpacks.
The byte order is the encapsulation's (0x0001 little endian, 0x0000 big endian). A buffer that
is too short or of another encapsulation raises :class:`~trc_monitor.errors.InputError`.
"""
from __future__ import annotations

import struct

from trc_monitor.errors import InputError

ACCEL_OFFSET = 200          # from the aligned start of the doubles
IMU_MIN_BYTES = 4 + 12 + 4 + 296


def _order(buf: bytes | memoryview) -> str:
    if len(buf) < 4:
        raise InputError(f'Imu CDR of {len(buf)} bytes is shorter than its header')
    kind = buf[1]
    if buf[0] != 0 or kind not in (0, 1):
        raise InputError(f'Imu CDR encapsulation {bytes(buf[:2]).hex()} is not plain CDR')
    return '<' if kind == 1 else '>'


def doubles_start(frame_len: int) -> int:
    """Byte offset (from the buffer start) of orientation.x for a frame_id of ``frame_len``."""
    p = 12 + frame_len                       # relative to the data start (after 4 bytes)
    return 4 + ((p + 7) // 8) * 8


def decode_imu(buf: bytes | memoryview) -> tuple[int, float, float, float, str]:
    """(stamp_ns, ax, ay, az, frame_id) of one serialized Imu message."""
    bo = _order(buf)
    if len(buf) < 16:
        raise InputError(f'Imu CDR of {len(buf)} bytes is too short for a header')
    sec, nsec, flen = struct.unpack_from(bo + 'iII', buf, 4)
    start = doubles_start(flen)
    end = start + ACCEL_OFFSET + 24
    if end > len(buf):
        raise InputError(f'Imu CDR of {len(buf)} bytes ends before linear_acceleration '
                         f'(needs {end}; frame_id length {flen})')
    ax, ay, az = struct.unpack_from(bo + 'ddd', buf, start + ACCEL_OFFSET)
    frame = bytes(buf[16:16 + max(flen - 1, 0)]).decode('utf-8', 'replace')
    return sec * 1_000_000_000 + nsec, ax, ay, az, frame
