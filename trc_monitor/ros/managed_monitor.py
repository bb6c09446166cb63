"""managed_comfort_monitor: the comfort monitor as a managed (lifecycle) node.

The ROS 2 managed-node convention for onboard equipment: the node starts *unconfigured* and a
supervisor drives it through ``/<node>/change_state``.

* **configure**: read the parameters, load the line and the predictions, make the (inactive)
  publishers. A bad value fails the transition with one logged error naming it; the node stays
  unconfigured and can be configured again once the parameter is fixed.
* **activate**: subscribe to the inputs, start ``/diagnostics``, enable the publishers.
* **deactivate**: unsubscribe and stop publishing; the windows, traverse and alerts in progress
  are kept, so a later activate goes on from there.
* **cleanup**: drop the publishers and the state (back to unconfigured).
* **shutdown**: from active, publish what the stream still held, then drop everything.

The parameters, callbacks and outputs are :class:`~trc_monitor.ros.monitor_io.MonitorIO`, the
same as ``comfort_monitor``'s.
"""
from __future__ import annotations

import sys
from typing import Any

from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from trc_monitor.base.errors import TrcError
from trc_monitor.ros.monitor_io import MonitorIO
from trc_monitor.ros.spinning import run_node

NODE_NAME = 'comfort_monitor'


class ManagedComfortMonitor(MonitorIO, LifecycleNode):
    """The lifecycle node: the same monitor, started and stopped by transitions."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.declare_monitor_parameters()     # raises TrcError: main() reports it
        self._inputs: list[Any] = []
        self._timer: Any = None
        self._pubs: list[Any] = []
        self.configured = False
        self.active = False

    # -- transitions ------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Build the configuration, core and publishers; FAILURE on bad parameters."""
        try:
            self.build_monitor()
        except TrcError as err:
            self.get_logger().error(f'configure failed: {err}')
            return TransitionCallbackReturn.FAILURE

        def create(msg_type: Any, topic: str, qos: Any) -> Any:
            pub = self.create_lifecycle_publisher(msg_type, topic, qos)
            self._pubs.append(pub)
            return pub
        self.make_publishers(create)
        self.configured = True
        self.get_logger().info(f'configured: line {self.cfg.line.name}, predictions '
                               f'{self.cfg.prediction_source}')
        return super().on_configure(state)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Subscribe to the inputs and start the diagnostics timer."""
        self._inputs = self.make_subscriptions()
        self._timer = self.create_timer(self.cfg.diagnostics_period_s, self.publish_diagnostics)
        self.active = True
        return super().on_activate(state)      # enables the lifecycle publishers

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop the inputs (the core keeps its state)."""
        self._stop_inputs()
        self.active = False
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Drop the core and the publishers."""
        self._drop()
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Publish what the stream held when active, then drop everything."""
        if state.label == 'active':
            self.shutdown()                    # the publishers are still enabled
        self._drop()
        return super().on_shutdown(state)

    def _stop_inputs(self) -> None:
        for sub in self._inputs:
            self.destroy_subscription(sub)
        self._inputs = []
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None

    def _drop(self) -> None:
        self._stop_inputs()
        self.active = False
        for pub in self._pubs:
            self.destroy_lifecycle_publisher(pub)
        self._pubs = []
        self.configured = False


def main(argv: list[str] | None = None) -> int:
    """The ``managed_comfort_monitor`` executable: 0 after a signal, 2 on bad parameters."""
    def finish(node: ManagedComfortMonitor) -> None:
        if node.active:
            node.shutdown()     # publish what the stream still held
    return run_node(argv, 'managed_comfort_monitor', ManagedComfortMonitor,
                    executor=lambda node: node.get_parameter('executor').value, finish=finish)


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
