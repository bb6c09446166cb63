"""The CDR layouts the monitor reads, and their decoders: one message, or many in bulk.

This module owns the layouts of ``sensor_msgs/Imu`` and ``nav_msgs/Odometry`` in CDR (plain
CDR, XCDR1; alignment counted from the first byte after the 4-byte encapsulation header):

``sensor_msgs/Imu``
    stamp (int32 sec, uint32 nanosec), frame_id (uint32 length with NUL, bytes), then, aligned to
    8, orientation (4 float64), its covariance (9), angular_velocity (3), its covariance (9),
    linear_acceleration (3) at +200 and its covariance (9): 296 bytes of doubles.
``nav_msgs/Odometry``
    stamp, frame_id, child_frame_id (aligned to 4), then, aligned to 8, pose.position (3 float64),
    orientation (4), covariance (36), twist.linear (3) at +344, angular (3) and covariance (36):
    680 bytes of doubles.

Only the strings move the doubles. Either byte order is read (encapsulation 0x0001 little
endian, 0x0000 big endian); no message object is built.

* :func:`decode_imu` decodes one Imu message (the live node's ``raw=True`` subscription) with
  two ``struct`` unpacks; a buffer that is too short (it must reach the end of
  linear_acceleration) or of another encapsulation raises
  :class:`~trc_monitor.base.errors.InputError`.
* :func:`decode_imu_bulk` and :func:`decode_odometry_bulk` decode the serialized messages of one
  topic lying in one byte buffer (``offsets`` and ``lengths`` say where each one is) in a
  compiled loop (numba). A message that is too short (it must hold all its doubles), or of
  another encapsulation, is not guessed at: its ``status`` is non-zero (:data:`STATUS_TEXT`,
  :class:`~trc_monitor.base.enums.DecodeStatus`) and its values are NaN, and the caller reports
  and drops it.

The tests check both against rclpy's serializer and rosbags' general deserializer.
"""
from __future__ import annotations

import struct

import numba
import numpy as np
from numpy.typing import NDArray

from trc_monitor.base.enums import DecodeStatus
from trc_monitor.base.errors import InputError

# plain ints, so that the compiled loops see constants
OK, SHORT, ENCAPSULATION = (int(DecodeStatus.OK), int(DecodeStatus.SHORT),
                            int(DecodeStatus.ENCAPSULATION))
STATUS_TEXT = {SHORT: 'ends before the fields read', ENCAPSULATION: 'not plain CDR'}
#: Bytes of the encapsulation header, the stamp and the frame_id length.
HEADER_BYTES = 16
#: Offsets from the aligned start of the doubles, and the doubles' length, per message type.
IMU_ACCEL = 200
ODOM_TWIST = 344
IMU_DOUBLES = 296
ODOM_DOUBLES = 680


def doubles_start(p: int) -> int:
    """Byte offset from the buffer start of the first double, aligned to 8.

    Parameters
    ----------
    p : int
        The position after the last string, relative to the data start (after the 4-byte
        encapsulation header); for an Imu it is ``12 + len(frame_id) + 1``.

    Returns
    -------
    int
    """
    return 4 + ((p + 7) // 8) * 8


# the same function for the compiled loops
_doubles_start = numba.njit(cache=True, inline='always')(doubles_start)


def _order(buf: bytes | memoryview) -> str:
    if len(buf) < 4:
        raise InputError(f'Imu CDR of {len(buf)} bytes is shorter than its header')
    kind = buf[1]
    if buf[0] != 0 or kind not in (0, 1):
        raise InputError(f'Imu CDR encapsulation {bytes(buf[:2]).hex()} is not plain CDR')
    return '<' if kind == 1 else '>'


def decode_imu(buf: bytes | memoryview) -> tuple[int, float, float, float, str]:
    """Decode one serialized ``sensor_msgs/Imu``.

    Parameters
    ----------
    buf : bytes or memoryview
        The CDR bytes, encapsulation header first.

    Returns
    -------
    tuple
        ``(stamp_ns, ax, ay, az, frame_id)``: the header stamp in ns, linear_acceleration in
        m/s^2 and the frame.

    Raises
    ------
    InputError
        When the buffer is shorter than the fields read or not plain CDR; the message says
        which.
    """
    bo = _order(buf)
    if len(buf) < HEADER_BYTES:
        raise InputError(f'Imu CDR of {len(buf)} bytes is too short for a header')
    sec, nsec, flen = struct.unpack_from(bo + 'iII', buf, 4)
    start = doubles_start(12 + flen)
    end = start + IMU_ACCEL + 24
    if end > len(buf):
        raise InputError(f'Imu CDR of {len(buf)} bytes ends before linear_acceleration '
                         f'(needs {end}; frame_id length {flen})')
    ax, ay, az = struct.unpack_from(bo + 'ddd', buf, start + IMU_ACCEL)
    frame = bytes(buf[HEADER_BYTES:HEADER_BYTES + max(flen - 1, 0)]).decode('utf-8', 'replace')
    return sec * 1_000_000_000 + nsec, ax, ay, az, frame


@numba.njit(cache=True, inline='always')
def _u32(buf: NDArray[np.uint8], p: int, little: bool) -> int:
    if little:
        return int(np.int64(buf[p]) | (np.int64(buf[p + 1]) << 8)
                   | (np.int64(buf[p + 2]) << 16) | (np.int64(buf[p + 3]) << 24))
    return int(np.int64(buf[p + 3]) | (np.int64(buf[p + 2]) << 8)
               | (np.int64(buf[p + 1]) << 16) | (np.int64(buf[p]) << 24))


@numba.njit(cache=True, inline='always')
def _f64(buf: NDArray[np.uint8], p: int, little: bool) -> float:
    tmp = np.empty(8, dtype=np.uint8)
    for i in range(8):
        tmp[i] = buf[p + i] if little else buf[p + 7 - i]
    return tmp.view(np.float64)[0]


@numba.njit(cache=True)
def _header(buf: NDArray[np.uint8], o: int, n: int) -> tuple[int, bool, int, int]:
    """(status, little, stamp_ns, position after frame_id relative to the data start)."""
    if n < HEADER_BYTES:
        return SHORT, True, 0, 0
    if buf[o] != 0 or buf[o + 1] > 1:
        return ENCAPSULATION, True, 0, 0
    little = buf[o + 1] == 1
    sec = _u32(buf, o + 4, little)
    if sec >= 2 ** 31:
        sec -= 2 ** 32
    nsec = _u32(buf, o + 8, little)
    flen = _u32(buf, o + 12, little)
    return OK, little, sec * 1_000_000_000 + nsec, 12 + flen


@numba.njit(cache=True)
def _imu_loop(buf: NDArray[np.uint8], offs: NDArray[np.int64], lens: NDArray[np.int64],
              stamp: NDArray[np.int64], raw: NDArray[np.uint8], little: NDArray[np.bool_],
              status: NDArray[np.int8]) -> None:
    """Stamps, and the 24 bytes of linear_acceleration (viewed as doubles after)."""
    for k in range(offs.size):
        o, n = offs[k], lens[k]
        st, lit, t, p = _header(buf, o, n)
        start = 0
        if st == OK:
            start = _doubles_start(p)
            if start + IMU_DOUBLES > n:
                st = SHORT
        if st == OK:
            q = o + start + IMU_ACCEL
            raw[k, :] = buf[q:q + 24]
            stamp[k] = t
        else:
            raw[k, :] = 0
            stamp[k] = 0
        little[k] = lit
        status[k] = st


@numba.njit(cache=True)
def _odom_loop(buf: NDArray[np.uint8], offs: NDArray[np.int64], lens: NDArray[np.int64],
               stamp: NDArray[np.int64], out: NDArray[np.float64],
               status: NDArray[np.int8]) -> None:
    for k in range(offs.size):
        o, n = offs[k], lens[k]
        st, little, t, p = _header(buf, o, n)
        if st == OK:
            p = ((p + 3) // 4) * 4                   # child_frame_id's length is a uint32
            if 4 + p + 4 > n:
                st = SHORT
            else:
                p += 4 + _u32(buf, o + 4 + p, little)
                start = _doubles_start(p)
                if start + ODOM_DOUBLES > n:
                    st = SHORT
                else:
                    stamp[k] = t
                    out[k, 0] = _f64(buf, o + start, little)               # pose x
                    out[k, 1] = _f64(buf, o + start + ODOM_TWIST, little)  # twist linear x
        if st != OK:
            stamp[k] = 0
            out[k, :] = np.nan
        status[k] = st


def _check(buf: NDArray[np.uint8], offs: NDArray[np.int64], lens: NDArray[np.int64]) -> None:
    if offs.shape != lens.shape:
        raise InputError(f'offsets shape {offs.shape} != lengths shape {lens.shape}')
    if offs.size and (offs.min() < 0 or (offs + lens).max() > buf.size or lens.min() < 0):
        raise InputError(f'a message lies outside the {buf.size}-byte buffer')


def decode_imu_bulk(buf: NDArray[np.uint8], offsets: NDArray[np.int64],
                    lengths: NDArray[np.int64]
                    ) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.int8]]:
    """Header stamps (ns), linear accelerations (n, 3) in m/s^2 and a status per message."""
    offs, lens = np.asarray(offsets, np.int64), np.asarray(lengths, np.int64)
    _check(buf, offs, lens)
    n = offs.size
    stamp, raw = np.empty(n, np.int64), np.empty((n, 24), np.uint8)
    little, status = np.empty(n, np.bool_), np.empty(n, np.int8)
    _imu_loop(buf, offs, lens, stamp, raw, little, status)
    acc = raw.view('<f8').astype(np.float64)          # (n, 3): x, y, z
    if not little.all():
        acc[~little] = raw[~little].view('>f8')
    acc[status != OK] = np.nan
    return stamp, acc, status


def decode_odometry_bulk(buf: NDArray[np.uint8], offsets: NDArray[np.int64],
                         lengths: NDArray[np.int64]
                         ) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64],
                                    NDArray[np.int8]]:
    """Header stamps (ns), pose.position.x (m), twist.linear.x (m/s) and a status per message."""
    offs, lens = np.asarray(offsets, np.int64), np.asarray(lengths, np.int64)
    _check(buf, offs, lens)
    stamp = np.empty(offs.size, np.int64)
    out = np.empty((offs.size, 2))
    status = np.empty(offs.size, np.int8)
    _odom_loop(buf, offs, lens, stamp, out, status)
    return stamp, out[:, 0].copy(), out[:, 1].copy(), status
