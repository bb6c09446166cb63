"""comfort_monitor: the live node. It declares parameters, converts messages, calls MonitorCore.

Run: ``comfort_monitor --ros-args --params-file config/comfort_monitor.yaml``. The parameters,
callbacks and outputs are those of :class:`~trc_monitor.ros.monitor_io.MonitorIO`, shared with
the managed (lifecycle) node ``managed_comfort_monitor``.
"""
from __future__ import annotations

import sys
from typing import Any

from rclpy.node import Node

from trc_monitor.ros.monitor_io import (  # noqa: F401  (re-exported QoS profiles)
    LATCHED_QOS,
    RELIABLE_QOS,
    SENSOR_QOS,
    MonitorIO,
)
from trc_monitor.ros.spinning import run_node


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
    return run_node(argv, 'comfort_monitor', ComfortMonitor,
                    executor=lambda node: node.cfg.executor,
                    finish=lambda node: node.shutdown())    # publish what the stream held


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
