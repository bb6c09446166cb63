"""trc_monitor: train ride comfort on slab track, measured and predicted (Sadeghi et al.).

The package core is importable without ROS; only :mod:`trc_monitor.ros` imports rclpy.
"""

__version__ = '0.1.0'
