"""The node executables' entry points (setup.py ``console_scripts``).

A node module imports rclpy, the monitor core, numpy and scipy: half a second or more in which
Python's own SIGINT handler is in force, until :func:`~trc_monitor.ros.spinning.init` sets the
node's. Ctrl-C in that window (or a launcher stopping its nodes just after it started them)
would end the process with a ``KeyboardInterrupt`` traceback of the import and death by SIGINT.
Each entry point here imports its node only when run, and an interrupt before the node has
set its handler ends the executable as a signal does later: quietly, exit 0.
"""
from __future__ import annotations

import sys
from collections.abc import Callable
from importlib import import_module


def run(module: str) -> int:
    """``module.main()``, an interrupt while it still starts being a clean stop (0)."""
    try:
        main: Callable[[], int] = import_module(module).main
        return main()
    except KeyboardInterrupt:       # before the node's own handler: stopped as asked
        print(f'{module.rsplit(".", 1)[-1]}: stopped while starting', file=sys.stderr)
        return 0


def comfort_monitor() -> int:
    """``comfort_monitor``: :func:`trc_monitor.ros.comfort_monitor.main`."""
    return run('trc_monitor.ros.comfort_monitor')


def managed_comfort_monitor() -> int:
    """``managed_comfort_monitor``: :func:`trc_monitor.ros.managed_monitor.main`."""
    return run('trc_monitor.ros.managed_monitor')


def trc_launch() -> int:
    """``trc_launch``: :func:`trc_monitor.ros.launch.main`."""
    return run('trc_monitor.ros.launch')


def interaction_sim() -> int:
    """``interaction_sim``: :func:`trc_monitor.ros.interaction_sim.main`."""
    return run('trc_monitor.ros.interaction_sim')
