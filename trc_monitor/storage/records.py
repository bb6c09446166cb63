"""Typed records of bag reading: topics, raw and decoded blocks, and the read report."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

IMU_TYPE = 'sensor_msgs/msg/Imu'
ODOM_TYPE = 'nav_msgs/msg/Odometry'


@dataclass(frozen=True, kw_only=True)
class TopicInfo:
    """One topic of a bag: name, message type, serialization and message count when known."""

    name: str
    msgtype: str
    encoding: str = 'cdr'
    count: int | None = None


@dataclass(frozen=True, kw_only=True)
class RawBlock:
    """Serialized messages of the wanted topics, in file order.

    ``stream[k]`` is the index of the topic (0 IMU, 1 odometry); message ``k``'s bytes are
    ``buf[offsets[k]:offsets[k] + lengths[k]]``; ``log_ns`` is the time it was recorded.
    """

    stream: NDArray[np.int64]
    log_ns: NDArray[np.int64]
    buf: NDArray[np.uint8]
    offsets: NDArray[np.int64]
    lengths: NDArray[np.int64]


@dataclass(frozen=True, kw_only=True)
class Restart:
    """An item of a speculative stream: everything it gave so far is void; it starts again.

    A sqlite3 file read from its pages in one pass (:mod:`trc_monitor.storage.sqlite_pages`)
    can fail a check after some of its rows were given. The stream then gives this item and
    starts again from its first row, the failed file read by SQLite. A consumer drops whatever
    it made of the items before it (``replay`` starts a new core); the reading report is reset
    by :func:`~trc_monitor.storage.reader.read_streams`, which notes ``reason`` once.
    """

    reason: str


@dataclass(frozen=True, kw_only=True)
class ImuArrays:
    """A block of IMU messages: log and header stamps [ns] and the (n, 3) accelerations [m/s^2]."""

    log_ns: NDArray[np.int64]
    stamp_ns: NDArray[np.int64]
    accel_mps2: NDArray[np.float64]           # (n, 3) sensor axes


@dataclass(frozen=True, kw_only=True)
class OdomArrays:
    """A block of odometry messages: log and header stamps [ns], pose x [m], forward speed [m/s].
    """

    log_ns: NDArray[np.int64]
    stamp_ns: NDArray[np.int64]
    pose_x_m: NDArray[np.float64]
    speed_mps: NDArray[np.float64]


@dataclass
class ReadReport:
    """What reading a bag met: problems in words, counts, and where it stopped (if it did)."""

    problems: list[str] = field(default_factory=list)
    stopped_at: int | None = None
    chunks: int = 0
    skipped_chunks: int = 0
    messages: dict[str, int] = field(default_factory=dict)
    bad_messages: dict[str, int] = field(default_factory=dict)
    log_backwards: dict[str, int] = field(default_factory=dict)

    def problem(self, text: str, *, stopped_at: int | None = None,
                skipped_chunks: int = 0) -> None:
        """Note a problem met while reading (and where reading stopped, chunks skipped)."""
        self.problems.append(text)
        if stopped_at is not None:
            self.stopped_at = stopped_at
        self.skipped_chunks += skipped_chunks

    def count(self, table: dict[str, int], topic: str, n: int) -> None:
        """Add ``n`` to ``topic``'s count in ``table``."""
        if n:
            table[topic] = table.get(topic, 0) + n


#: custom_data keys of a bag's metadata.yaml that set monitor parameters (text -> value)
CUSTOM_PARAMETERS: dict[str, tuple[str, type]] = {
    'trc_monitor.line': ('line', str),
    'trc_monitor.vehicle': ('vehicle', str),
    'trc_monitor.vertical_axis': ('vertical_axis', str),
    'trc_monitor.lateral_axis': ('lateral_axis', str),
    'trc_monitor.start_chainage_m': ('start_chainage_m', float),
    'trc_monitor.chainage_direction': ('chainage_direction', int),
    'trc_monitor.vehicle_id': ('vehicle_id', str),
}
