"""The node executables' entry points (setup.py ``console_scripts``).

A node module imports rclpy, the monitor core, numpy and scipy: half a second or more in which
Python's own SIGINT handler is in force, until :func:`~trc_monitor.ros.spinning.init` sets the
node's. Ctrl-C in that window (or a launcher stopping its nodes just after it started them)
would end the process with a ``KeyboardInterrupt`` traceback of the import and death by SIGINT.
Each entry point here imports its node only when run, and an interrupt before the node has
set its handler ends the executable as a signal does later: quietly, exit 0.

Until then SIGINT and SIGTERM are only remembered (:func:`asked_to_stop`), not acted on:
Python's own SIGINT handler raises ``KeyboardInterrupt`` wherever the interpreter is, and in a
callback that the import machinery or the garbage collector runs (a weak reference's, a
``__del__``) such an exception is printed ("Exception ignored in ...") and dropped, so the
node started as if no Ctrl-C had come (seen in ``test_node_process.py`` under load:
``trc_launch`` ran on). The node's own handler (:func:`~trc_monitor.ros.spinning.init`, the
launcher's) takes over and stops at once if a signal came before it. A second signal while
starting raises, for a start that hangs. Before :func:`run` sets this (Python's own start-up
and site, the first 30-40 ms) a signal still meets Python's defaults. ``trc play`` and
``trc record`` start their nodes inside :func:`starting` too (``cli/bagtools.py``).
"""
from __future__ import annotations

import signal
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from importlib import import_module
from types import FrameType

#: the signals :func:`run` remembers until the node's own handler takes over
SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: the signals that came while this executable started, before its node's own handler
_ASKED: list[int] = []


def _remember(signum: int, frame: FrameType | None) -> None:
    if _ASKED:                      # a second signal: the start may hang, stop it now
        raise KeyboardInterrupt
    _ASKED.append(signum)


def asked_to_stop() -> bool:
    """Whether SIGINT or SIGTERM came while this executable started (before its node's
    handler)."""
    return bool(_ASKED)


@contextmanager
def starting() -> Iterator[None]:
    """SIGINT and SIGTERM remembered, not acted on, while a ROS executable starts (module text).

    A node's own handler set inside takes over and is kept; otherwise the handlers before are
    back at the end. :func:`asked_to_stop` tells whether a signal came.
    """
    _ASKED.clear()
    previous = {sig: signal.signal(sig, _remember) for sig in SIGNALS}
    try:
        yield
    finally:                        # the node's own handler, once set, stays to the end
        for sig, handler in previous.items():
            if signal.getsignal(sig) is _remember:
                signal.signal(sig, handler)
        _ASKED.clear()              # a later start in this process is not stopped by it


def run(module: str) -> int:
    """``module.main()``, a signal while it still starts being a clean stop (0)."""
    try:
        with starting():
            main: Callable[[], int] = import_module(module).main
            if _ASKED:              # during the imports: the node is not started
                raise KeyboardInterrupt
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
