"""``trc record OUT --topics ...``: record topics into a rosbag2 MCAP bag (zstd chunks).

Topics are subscribed raw (the bytes as they arrived) once the graph shows a publisher; a topic
that appears later is picked up by a discovery timer. The subscription's QoS adapts to what the
publishers offer, and every offered profile is stored in metadata.yaml (``bag_qos.py``); a
publisher that appears later and would not match is met by subscribing again, compatibly. Every
connection carries its message definition (rosbags' Kilted typestore plus ``trc_monitor_msgs``),
so Foxglove and any MCAP reader open the bag. Messages are stamped with the node's clock at
receipt (``use_sim_time`` follows ``/clock``). The bag is closed, and its metadata written, on
SIGINT/SIGTERM or after ``--duration``.
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from trc_monitor.base.errors import BagError
from trc_monitor.ros.bag_player import message_class
from trc_monitor.ros.bag_qos import request_for, to_bag_qos
from trc_monitor.storage.playback import recording_typestore


class BagRecorder(Node):
    """A node that records topics into a new rosbag2 bag, with the QoS their publishers offer."""

    def __init__(self, out: Path, *, topics: tuple[str, ...], **kwargs: Any) -> None:
        super().__init__('trc_bag_recorder', **kwargs)
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
        if out.exists():
            raise BagError(f'{out}: exists; choose a new folder')
        self.ts = recording_typestore()
        self.writer = Writer(out, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self.writer.open()
        self.topics = topics
        self.conns: dict[str, Any] = {}
        self.subs: dict[str, Any] = {}
        self.qos: dict[str, QoSProfile] = {}
        self.classes: dict[str, Any] = {}
        self.counts: dict[str, int] = {}
        self.warned: set[str] = set()
        self.discover()
        self.create_timer(0.2, self.discover)

    def discover(self) -> None:
        """Subscribe to the wanted topics that have appeared (with the QoS offered)."""
        for name, types in self.get_topic_names_and_types():
            if name not in self.topics:
                continue
            offered = [i.qos_profile for i in self.get_publishers_info_by_topic(name)]
            if name in self.conns:
                self.adapt(name, offered)
                continue
            if not offered:
                continue            # only subscribers so far: nothing to record yet
            msgtype = types[0]
            cls = message_class(msgtype)
            if cls is None or msgtype not in self.ts.types:
                if name not in self.warned:
                    self.get_logger().warning(f'{name}: type {msgtype} is unknown; not recorded')
                    self.warned.add(name)
                continue
            self.conns[name] = self.writer.add_connection(
                name, msgtype, typestore=self.ts,
                offered_qos_profiles=[to_bag_qos(q) for q in offered])
            self.counts[name] = 0
            self.classes[name] = cls
            self.subscribe(name, request_for(offered))

    def subscribe(self, name: str, qos: QoSProfile) -> None:
        """Subscribe to topic ``name`` with ``qos`` (serialized messages)."""
        self.qos[name] = qos
        self.subs[name] = self.create_subscription(
            self.classes[name], name, lambda data, n=name: self.on_message(n, data), qos,
            raw=True)

    def adapt(self, name: str, offered: list[QoSProfile]) -> None:
        """Store the profiles of new publishers; subscribe again if one would not match."""
        stored = self.conns[name].ext.offered_qos_profiles   # metadata.yaml is written from it
        for q in offered:
            bag_q = to_bag_qos(q)
            if bag_q not in stored:
                stored.append(bag_q)
        want, have = request_for(offered), self.qos[name]
        unmatched = ((have.reliability == ReliabilityPolicy.RELIABLE
                      and want.reliability == ReliabilityPolicy.BEST_EFFORT)
                     or (have.durability == DurabilityPolicy.TRANSIENT_LOCAL
                         and want.durability == DurabilityPolicy.VOLATILE))
        if unmatched:            # only ever relaxed, so nothing latched is received twice
            self.destroy_subscription(self.subs[name])
            self.subscribe(name, QoSProfile(
                history=have.history, depth=have.depth,
                reliability=(ReliabilityPolicy.BEST_EFFORT
                             if want.reliability == ReliabilityPolicy.BEST_EFFORT
                             else have.reliability),
                durability=(DurabilityPolicy.VOLATILE
                            if want.durability == DurabilityPolicy.VOLATILE
                            else have.durability)))
            self.get_logger().info(f'{name}: a new publisher offers other QoS; subscribed '
                                   'again to match it')

    def on_message(self, name: str, data: bytes) -> None:
        """Write one serialized message of topic ``name`` at the receive time."""
        t = int(self.get_clock().now().nanoseconds)
        self.writer.write(self.conns[name], t, data)
        self.counts[name] += 1

    def close(self) -> None:
        """Close the bag writer (writes metadata.yaml)."""
        self.writer.close()


def main(argv: list[str] | None = None, *, out: str, topics: tuple[str, ...],
         duration_s: float | None) -> int:
    """Run by ``trc record``; returns the exit code."""
    import threading

    import rclpy

    from trc_monitor.ros.spinning import init, make_executor, spin_until_stopped
    stop = init(sys.argv[:1] if argv is None else argv)
    try:
        node = BagRecorder(Path(out), topics=topics)
        executor = make_executor('single')
        executor.add_node(node)
        timer = None
        if duration_s is not None:
            timer = threading.Timer(duration_s, stop.set)
            timer.start()
        try:
            spin_until_stopped(executor, stop, period_s=0.05)
        finally:
            if timer is not None:
                timer.cancel()
            node.close()
            node.destroy_node()
        missing = [t for t in topics if t not in node.conns]
        print(f'recorded {sum(node.counts.values())} messages into {out}: '
              + ', '.join(f'{k} {v}' for k, v in sorted(node.counts.items())), file=sys.stderr)
        if missing:
            print('warning: never seen: ' + ', '.join(missing), file=sys.stderr)
        return 0
    finally:
        if rclpy.ok():
            rclpy.try_shutdown()
