"""The comfort monitor's logic, without ROS: axes, position, predictions, alerts, diagnostics.

``trc_monitor.ros.comfort_monitor`` only converts messages and calls :class:`MonitorCore`; the
offline replay calls the same class, so live and replayed numbers are the same.
"""
