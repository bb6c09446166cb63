"""``trc play``: publish a recorded bag into the ROS graph at its recorded pace (or R times it).

The replacement for ``ros2 bag play``, which is not on PyPI. Each topic gets a publisher of its
generated message class; the recorded bytes are published as they are (no deserialization).
Each publisher offers the QoS the topic was recorded with (``offered_qos_profiles``: a
latched topic is latched again, a best-effort one best effort; ``bag_qos.py``).
``/clock`` (``rosgraph_msgs/Clock``) carries the bag time at ``clock_hz``, so nodes started with
``use_sim_time:=true`` follow the recording.
"""
from __future__ import annotations

import importlib
import sys
import time
from pathlib import Path
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from trc_monitor.base.errors import BagError
from trc_monitor.ros.bag_qos import playback_qos
from trc_monitor.ros.convert import to_time
from trc_monitor.storage.playback import PlaybackClock
from trc_monitor.storage.reader import open_bag

WAIT_S = 30.0
PLAY_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def message_class(msgtype: str) -> Any:
    """``'sensor_msgs/msg/Imu'`` -> the generated class, or None when it is not installed."""
    pkg, _, name = msgtype.rpartition('/msg/')
    try:
        return getattr(importlib.import_module(f'{pkg}.msg'), name)
    except (ImportError, AttributeError):
        return None


class BagPlayer(Node):
    """A node that publishes a bag's messages at their recorded pace, and ``/clock``."""

    def __init__(self, bag: Path, *, topics: tuple[str, ...], rate: float, loop: bool,
                 clock_hz: float, **kwargs: Any) -> None:
        super().__init__('trc_bag_player', **kwargs)
        from rosbags.highlevel import AnyReader, AnyReaderError
        self.bag, self.rate, self.loop, self.clock_hz = bag, rate, loop, clock_hz
        open_bag(bag)            # the same checks and messages as trc replay
        try:
            self.reader = AnyReader([bag])
            self.reader.open()
        except (AnyReaderError, OSError) as err:
            raise BagError(f'{bag}: cannot open for playback: {err}') from err
        known = {c.topic for c in self.reader.connections}
        missing = [t for t in topics if t not in known]
        if missing:
            raise BagError(f'{bag}: no topic {missing[0]!r}; the bag has: '
                           + ', '.join(sorted(known)))
        self.pubs: dict[int, Any] = {}
        self.skipped: list[str] = []
        for c in self.reader.connections:
            if topics and c.topic not in topics:
                continue
            cls = message_class(c.msgtype)
            if cls is None:
                self.skipped.append(f'{c.topic} ({c.msgtype}: no generated class installed)')
                continue
            recorded = getattr(c.ext, 'offered_qos_profiles', None) or []
            qos = playback_qos(recorded) if recorded else PLAY_QOS
            self.pubs[c.id] = self.create_publisher(cls, c.topic, qos)
        self.clock_pub = self.create_publisher(Clock, '/clock', 10)
        self.published = 0

    def close(self) -> None:
        """Close the bag reader."""
        self.reader.close()

    def wait_for_subscribers(self, stop: Any, *, timeout_s: float) -> bool:
        """Wait until every publisher has a matched subscription (True), or the timeout."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end and not stop.is_set():
            if all(p.get_subscription_count() > 0 for p in self.pubs.values()):
                return True
            time.sleep(0.05)
        return False

    def publish_clock(self, bag_ns: int) -> None:
        """Publish ``bag_ns`` on ``/clock``."""
        self.clock_pub.publish(Clock(clock=to_time(bag_ns)))

    def play_once(self, stop: Any) -> bool:
        """One pass at the recorded pace; False when stopped by a signal."""
        conns = [c for c in self.reader.connections if c.id in self.pubs]
        first = self.reader.start_time
        pace = PlaybackClock(first_log_ns=first, start_ns=time.monotonic_ns(), rate=self.rate)
        tick = int(1e9 / self.clock_hz)
        next_clock = pace.start_ns
        for conn, log, raw in self.reader.messages(connections=conns):
            due = pace.due_ns(log)
            while True:
                now = time.monotonic_ns()
                if stop.is_set():
                    return False
                if now >= next_clock:
                    self.publish_clock(pace.bag_time_ns(now))
                    next_clock = now + tick
                if now >= due:
                    break
                time.sleep(min(due - now, max(next_clock - now, 0)) * 1e-9)
            self.pubs[conn.id].publish(bytes(raw))
            self.published += 1
        self.publish_clock(self.reader.end_time)
        return True


def main(argv: list[str] | None = None, *, bag: str, topics: tuple[str, ...], rate: float,
         loop: bool, clock_hz: float, delay_s: float, wait: bool = False) -> int:
    """Run by ``trc play``; returns the exit code."""
    import rclpy

    from trc_monitor.ros.spinning import init
    stop = init(sys.argv[:1] if argv is None else argv)
    try:
        node = BagPlayer(Path(bag), topics=topics, rate=rate, loop=loop, clock_hz=clock_hz)
        for s in node.skipped:
            print(f'warning: not played: {s}', file=sys.stderr)
        try:
            if wait and not node.wait_for_subscribers(stop, timeout_s=WAIT_S):
                print(f'warning: not every topic had a subscriber within {WAIT_S:g} s',
                      file=sys.stderr)
            time.sleep(delay_s)    # let subscribers discover the publishers first
            while node.play_once(stop) and node.loop:
                pass
            time.sleep(0.3)        # let the last messages leave before the context goes
            print(f'played {node.published} messages from {bag}', file=sys.stderr)
        finally:
            node.close()
            node.destroy_node()
        return 0
    finally:
        if rclpy.ok():
            rclpy.try_shutdown()
