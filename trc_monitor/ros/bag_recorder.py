"""``trc record OUT --topics ...``: record topics into a rosbag2 MCAP bag (zstd chunks).

Topics are subscribed raw (the bytes as they arrived) once the graph shows their type; a topic
that appears later is picked up by a discovery timer. Every connection carries its message
definition (rosbags' Kilted typestore plus ``trc_monitor_msgs``), so Foxglove and any MCAP reader
open the bag. Messages are stamped with the node's clock at receipt (``use_sim_time`` follows
``/clock``). The bag is closed, and its metadata written, on SIGINT/SIGTERM or after
``--duration``.
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from trc_monitor.bags.playback import recording_typestore
from trc_monitor.errors import BagError
from trc_monitor.ros.bag_player import message_class

RECORD_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
LATCHED_TOPICS = ('/trc/alerts', '/trc/segment_prediction')


class BagRecorder(Node):
    def __init__(self, out: Path, *, topics: tuple[str, ...]) -> None:
        super().__init__('trc_bag_recorder')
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
        self.subs: list[Any] = []
        self.counts: dict[str, int] = {}
        self.warned: set[str] = set()
        self.discover()
        self.create_timer(0.2, self.discover)

    def discover(self) -> None:
        for name, types in self.get_topic_names_and_types():
            if name not in self.topics or name in self.conns:
                continue
            msgtype = types[0]
            cls = message_class(msgtype)
            if cls is None or msgtype not in self.ts.types:
                if name not in self.warned:
                    self.get_logger().warning(f'{name}: type {msgtype} is unknown; not recorded')
                    self.warned.add(name)
                continue
            self.conns[name] = self.writer.add_connection(name, msgtype, typestore=self.ts)
            self.counts[name] = 0
            qos = RECORD_QOS
            if name in LATCHED_TOPICS:
                qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                                 reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self.subs.append(self.create_subscription(
                cls, name, lambda data, n=name: self.on_message(n, data), qos, raw=True))

    def on_message(self, name: str, data: bytes) -> None:
        t = int(self.get_clock().now().nanoseconds)
        self.writer.write(self.conns[name], t, data)
        self.counts[name] += 1

    def close(self) -> None:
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
