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
  :class:`~trc_monitor.base.errors.InputError`; :func:`decode_odometry` the same for one
  Odometry message (it must hold all its doubles, as in bulk).
* :func:`decode_imu_bulk` and :func:`decode_odometry_bulk` decode the serialized messages of one
  topic lying in one byte buffer (``offsets`` and ``lengths`` say where each one is), all at
  once with numpy gathers (no compiler, so no start-up cost). A message that is too short (it
  must hold all its doubles), or of another encapsulation, is not guessed at: its ``status``
  is non-zero (:data:`STATUS_TEXT`, :class:`~trc_monitor.base.enums.DecodeStatus`) and its
  values are NaN, and the caller reports and drops it.

The tests check both against rclpy's serializer and rosbags' general deserializer.
"""
from __future__ import annotations

import struct
from typing import Any

import numpy as np
from numpy.typing import NDArray

from trc_monitor.base.enums import DecodeStatus
from trc_monitor.base.errors import InputError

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


def _order(buf: bytes | memoryview, name: str = 'Imu') -> str:
    if len(buf) < 4:
        raise InputError(f'{name} CDR of {len(buf)} bytes is shorter than its header')
    kind = buf[1]
    if buf[0] != 0 or kind not in (0, 1):
        raise InputError(f'{name} CDR encapsulation {bytes(buf[:2]).hex()} is not plain CDR')
    return '<' if kind == 1 else '>'


def _one_header(buf: bytes | memoryview, name: str) -> tuple[str, int, int, int]:
    """Byte order, stamp (sec, nanosec) and frame_id length of one message of type ``name``."""
    bo = _order(buf, name)
    if len(buf) < HEADER_BYTES:
        raise InputError(f'{name} CDR of {len(buf)} bytes is too short for a header')
    sec, nsec, flen = struct.unpack_from(bo + 'iII', buf, 4)
    return bo, sec, nsec, flen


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
    bo, sec, nsec, flen = _one_header(buf, 'Imu')
    start = doubles_start(12 + flen)
    end = start + IMU_ACCEL + 24
    if end > len(buf):
        raise InputError(f'Imu CDR of {len(buf)} bytes ends before linear_acceleration '
                         f'(needs {end}; frame_id length {flen})')
    ax, ay, az = struct.unpack_from(bo + 'ddd', buf, start + IMU_ACCEL)
    frame = bytes(buf[HEADER_BYTES:HEADER_BYTES + max(flen - 1, 0)]).decode('utf-8', 'replace')
    return sec * 1_000_000_000 + nsec, ax, ay, az, frame


def decode_odometry(buf: bytes | memoryview) -> tuple[int, float, float]:
    """Decode one serialized ``nav_msgs/Odometry``.

    Parameters
    ----------
    buf : bytes or memoryview
        The CDR bytes, encapsulation header first.

    Returns
    -------
    tuple
        ``(stamp_ns, pose_x_m, speed_mps)``: the header stamp in ns, pose.position.x and
        twist.linear.x.

    Raises
    ------
    InputError
        When the buffer is not plain CDR, or ends before its strings or before the last of its
        680 bytes of doubles (the rule of :func:`decode_odometry_bulk`, so the node and a
        replay of its recording keep the same messages); the message says which.
    """
    bo, sec, nsec, flen = _one_header(buf, 'Odometry')
    p = ((12 + flen + 3) // 4) * 4                   # child_frame_id's length, aligned to 4
    if 4 + p + 4 > len(buf):
        raise InputError(f'Odometry CDR of {len(buf)} bytes ends before child_frame_id '
                         f'(frame_id length {flen})')
    (clen,) = struct.unpack_from(bo + 'I', buf, 4 + p)
    start = doubles_start(p + 4 + clen)
    end = start + ODOM_DOUBLES
    if end > len(buf):
        raise InputError(f'Odometry CDR of {len(buf)} bytes ends before its doubles end '
                         f'(needs {end}; frame_id length {flen}, child_frame_id {clen})')
    (x,) = struct.unpack_from(bo + 'd', buf, start)
    (v,) = struct.unpack_from(bo + 'd', buf, start + ODOM_TWIST)
    return sec * 1_000_000_000 + nsec, x, v


def gather(buf: NDArray[np.uint8], dtype: Any, pos: NDArray[np.int64]) -> NDArray[Any]:
    """Items of ``dtype`` (e.g. ``'<u4'``, or a structured dtype) starting at byte positions
    ``pos`` of ``buf``.

    Read through a view whose items start at *every* byte (unaligned reads), so one fancy index
    gathers a field of many messages. A structured dtype is gathered as raw bytes of its size
    and viewed as its fields, so several fields of a message come in one gather. The caller
    bounds ``pos``: ``pos + itemsize <= buf.size``.
    """
    dt = np.dtype(dtype)
    size = dt.itemsize
    raw = dt if dt.fields is None else np.dtype((np.void, size))
    view = np.ndarray((max(buf.size - size + 1, 0),), dtype=raw, buffer=buf, strides=(1,))
    out = view[pos]
    return out if raw is dt else out.view(dt)


def _head(order: str) -> np.dtype[Any]:
    return np.dtype([('zero', 'u1'), ('kind', 'u1'), ('options', order + 'u2'),
                     ('sec', order + 'i4'), ('nsec', order + 'u4'), ('flen', order + 'u4')])


#: The first :data:`HEADER_BYTES` of a message in each byte order: the encapsulation (a zero
#: byte, then 0 big or 1 little endian), its options, the stamp and frame_id's length.
HEAD = {'<': _head('<'), '>': _head('>')}


def _read(buf: NDArray[np.uint8], kind: str, pos: NDArray[np.int64],
          little: NDArray[np.bool_], count: int = 1) -> NDArray[Any]:
    """``count`` consecutive items of ``kind`` ('u4', 'f8') at each byte position ``pos``, each
    message in its byte order: an (n,) array, or (n, count) when ``count > 1``. One gather."""
    raw = gather(buf, np.dtype((np.void, np.dtype(kind).itemsize * count)), pos)
    out = raw.view('<' + kind).reshape(-1, count)
    if not little.all():
        big = ~little
        out[big] = raw[big].view('>' + kind).reshape(-1, count)
    return out if count > 1 else out.reshape(-1)


def _header(buf: NDArray[np.uint8], o: NDArray[np.int64]
            ) -> tuple[NDArray[np.bool_], NDArray[np.bool_], NDArray[np.int64], NDArray[np.int64]]:
    """The headers of the messages at ``o`` (each at least :data:`HEADER_BYTES` long), in one
    gather (:data:`HEAD`): which are not plain CDR, which are little endian, the stamps (ns) and
    the positions after frame_id (relative to the data start)."""
    raw = gather(buf, np.dtype((np.void, HEADER_BYTES)), o)
    h = raw.view(HEAD['<'])
    bad = (h['zero'] != 0) | (h['kind'] > 1)
    little = h['kind'] == 1
    sec, nsec = h['sec'].astype(np.int64), h['nsec'].astype(np.int64)
    after = 12 + h['flen'].astype(np.int64)
    if not little.all():                # big endian (or not CDR at all: dropped by the caller)
        big = ~little
        hb = raw[big].view(HEAD['>'])
        sec[big], nsec[big], after[big] = hb['sec'], hb['nsec'], 12 + hb['flen'].astype(np.int64)
    return bad, little, sec * 1_000_000_000 + nsec, after


def _drop(status: NDArray[np.int8], k: NDArray[np.intp] | None, bad: NDArray[np.bool_],
          code: int, *arrays: NDArray[Any]) -> tuple[NDArray[np.intp], list[NDArray[Any]]]:
    """Give the ``bad`` ones of the messages still decoded (indices ``k``, None for all) the
    status ``code``; the indices and the ``arrays`` (one item per message) of the others."""
    keep = ~bad
    status[np.flatnonzero(bad) if k is None else k[bad]] = code
    return (np.flatnonzero(keep) if k is None else k[keep]), [a[keep] for a in arrays]


def _doubles_at(after: NDArray[np.int64]) -> NDArray[np.int64]:
    return 4 + ((after + 7) // 8) * 8


def _check(buf: NDArray[np.uint8], offs: NDArray[np.int64], lens: NDArray[np.int64]) -> None:
    if offs.shape != lens.shape:
        raise InputError(f'offsets shape {offs.shape} != lengths shape {lens.shape}')
    if offs.size and (offs.min() < 0 or (offs + lens).max() > buf.size or lens.min() < 0):
        raise InputError(f'a message lies outside the {buf.size}-byte buffer')


def _headers(buf: NDArray[np.uint8], offs: NDArray[np.int64], lens: NDArray[np.int64],
             status: NDArray[np.int8]) -> tuple[NDArray[np.intp] | None, list[NDArray[Any]]]:
    """The messages with a whole plain-CDR header (their indices, None for all) and their
    offsets, lengths, byte order (little), stamps and positions after frame_id."""
    k = None
    o, n = offs, lens
    short = n < HEADER_BYTES
    if short.any():
        k, (o, n) = _drop(status, k, short, SHORT, o, n)
    bad, little, t, after = _header(buf, o)
    kept = [o, n, little, t, after]
    if bad.any():
        k, kept = _drop(status, k, bad, ENCAPSULATION, *kept)
    return k, kept


def decode_imu_bulk(buf: NDArray[np.uint8], offsets: NDArray[np.int64],
                    lengths: NDArray[np.int64]
                    ) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.int8]]:
    """Header stamps (ns), linear accelerations (n, 3) in m/s^2 and a status per message.

    Vectorised numpy: the header and the three accelerations are each gathered for all
    messages at once (one gather each) from views that start at every byte, so no per-message
    Python and no compiler. While every message decodes, nothing is indexed by message.
    """
    offs, lens = np.asarray(offsets, np.int64), np.asarray(lengths, np.int64)
    _check(buf, offs, lens)
    n = offs.size
    status = np.full(n, OK, np.int8)
    k, (o, m, little, t, after) = _headers(buf, offs, lens, status)
    start = _doubles_at(after)
    short = start + IMU_DOUBLES > m
    if short.any():
        k, (o, little, t, start) = _drop(status, k, short, SHORT, o, little, t, start)
    got = _read(buf, 'f8', o + start + IMU_ACCEL, little, 3)
    if k is None:                                   # every message decoded
        return t, got, status
    stamp, acc = np.zeros(n, np.int64), np.full((n, 3), np.nan)
    stamp[k], acc[k] = t, got
    return stamp, acc, status


def decode_odometry_bulk(buf: NDArray[np.uint8], offsets: NDArray[np.int64],
                         lengths: NDArray[np.int64]
                         ) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64],
                                    NDArray[np.int8]]:
    """Header stamps (ns), pose.position.x (m), twist.linear.x (m/s) and a status per message."""
    offs, lens = np.asarray(offsets, np.int64), np.asarray(lengths, np.int64)
    _check(buf, offs, lens)
    n = offs.size
    status = np.full(n, OK, np.int8)
    k, (o, m, little, t, after) = _headers(buf, offs, lens, status)
    p = ((after + 3) // 4) * 4                       # child_frame_id's length is a uint32
    short = 4 + p + 4 > m
    if short.any():
        k, (o, m, little, t, p) = _drop(status, k, short, SHORT, o, m, little, t, p)
    p = p + 4 + _read(buf, 'u4', o + 4 + p, little).astype(np.int64)
    start = _doubles_at(p)
    short = start + ODOM_DOUBLES > m
    if short.any():
        k, (o, little, t, start) = _drop(status, k, short, SHORT, o, little, t, start)
    q = o + start
    gx, gv = _read(buf, 'f8', q, little), _read(buf, 'f8', q + ODOM_TWIST, little)
    if k is None:
        return t, gx, gv, status
    stamp, x, v = np.zeros(n, np.int64), np.full(n, np.nan), np.full(n, np.nan)
    stamp[k], x[k], v[k] = t, gx, gv
    return stamp, x, v, status
