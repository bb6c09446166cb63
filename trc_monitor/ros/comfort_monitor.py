"""comfort_monitor: the live node. It declares parameters, converts messages, calls MonitorCore.

Run: ``comfort_monitor --ros-args --params-file config/comfort_monitor.yaml``. The parameters,
callbacks and outputs are those of :class:`~trc_monitor.ros.monitor_io.MonitorIO`, shared with
the managed (lifecycle) node ``managed_comfort_monitor``.
"""
from __future__ import annotations

import sys
from typing import Any

import rclpy
from rclpy.node import Node

from trc_monitor.base.errors import TrcError
from trc_monitor.ros.monitor_io import (  # noqa: F401  (re-exported QoS profiles)
    LATCHED_QOS,
    RELIABLE_QOS,
    SENSOR_QOS,
    MonitorIO,
)
from trc_monitor.ros.spinning import init, make_executor, spin_until_stopped


class ComfortMonitor(MonitorIO, Node):
    """The node. Its tests call the callbacks directly; no spinning is needed for the logic."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('comfort_monitor', **kwargs)
        self.declare_monitor_parameters()     # raises TrcError: main() reports it
        self.build_monitor()
        self.make_publishers(self.create_publisher)
        self._inputs = self.make_subscriptions()
        self.create_timer(self.cfg.diagnostics_period_s, self.publish_diagnostics)


def main(argv: list[str] | None = None) -> int:
    """The ``comfort_monitor`` executable: 0 after a signal, 2 on bad parameters."""
    args = sys.argv if argv is None else argv
    stop = init(args)
    try:
        try:
            node = ComfortMonitor()
        except TrcError as err:
            print(f'error: comfort_monitor: {err}', file=sys.stderr)
            return 2
        executor = make_executor(node.cfg.executor)
        executor.add_node(node)
        try:
            spin_until_stopped(executor, stop)
        finally:
            if rclpy.ok():
                node.shutdown()     # publish what the stream still held
            node.destroy_node()
        return 0
    finally:
        if rclpy.ok():
            rclpy.try_shutdown()


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
