"""One way to start and spin every node of this package.

* ``EventsExecutor.spin()`` of the Kilted PyPI wheel (rclpy 9.1.2) busy-waits: 100 % of a core with
  nothing to do, and it does not return on SIGINT. ``spin_once`` with a timeout sleeps properly,
  so :func:`spin_until_stopped` loops on it.
* rclpy's own signal handler shuts the context down at once, and then a node can no longer
  publish what it still holds. :func:`init` installs handlers that only ask the loop to stop, so
  a node flushes its last windows and traverses before the context goes.
"""
from __future__ import annotations

import re
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from types import FrameType
from typing import get_args

import rclpy
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from trc_monitor.base.enums import ExecutorKind
from trc_monitor.base.errors import InputError, TrcError
from trc_monitor.ros.entry import asked_to_stop

EXECUTORS: tuple[ExecutorKind, ...] = get_args(ExecutorKind)
#: what building a node raises for a bad argument or parameter: ours, and rclpy's for what it
#: checks itself (``use_sim_time`` of the wrong type, a node name remapped to an invalid one)
START_ERRORS: tuple[type[Exception], ...] = (TrcError, ParameterException,
                                             NameValidationException,
                                             rclpy_implementation.RCLError)
#: rcl's error text ends each cause with where in its C sources it was raised
_RCL_PLACE = re.compile(r', at /[^,]*?:\d+')


def rcl_text(err: Exception) -> str:
    """An rcl error's message without the C source places (``, at /.../arguments.c:352``)."""
    text = _RCL_PLACE.sub('', str(err))
    return text.removeprefix('failed to initialize rcl: ')


def start_error_text(err: Exception) -> str:
    """What the ``error:`` line says of one of :data:`START_ERRORS` (a node's ROS arguments,
    given as ``cli_args``, are parsed by rcl when the node is made)."""
    if isinstance(err, rclpy_implementation.RCLError):
        return f'the ROS arguments are refused: {rcl_text(err)}'
    return str(err)


def init(args: Sequence[str]) -> threading.Event:
    """``rclpy.init`` with SIGINT/SIGTERM setting the returned event instead of shutting down.

    ROS arguments rcl refuses (``--params-file`` of a file that does not open or parse, ``-p
    name`` without a value) raise :class:`InputError` with rcl's reason.
    """
    stop = threading.Event()
    try:
        rclpy.init(args=list(args), signal_handler_options=SignalHandlerOptions.NO)
    except rclpy_implementation.RCLError as err:
        # a bad --ros-args: a parameter file that does not open or parse, a malformed -p
        raise InputError(f'the ROS arguments are refused: {rcl_text(err)}') from err

    def handler(signum: int, frame: FrameType | None) -> None:
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    if asked_to_stop():             # Ctrl-C while the executable started (ros/entry.py)
        stop.set()
    return stop


def make_executor(kind: ExecutorKind = 'events') -> Executor:
    """``'events'``: an EventsExecutor; ``'single'``: a SingleThreadedExecutor."""
    if kind not in EXECUTORS:
        raise ValueError(f'{kind=} must be one of {EXECUTORS}')
    return EventsExecutor() if kind == 'events' else SingleThreadedExecutor()


def spin_until_stopped(executor: Executor, stop: threading.Event, *,
                       period_s: float = 0.1, also: Callable[[], bool] | None = None) -> None:
    """Spin until ``stop`` is set (a signal), ``also()`` is true, or rclpy shuts down."""
    try:
        while rclpy.ok() and not stop.is_set() and not (also is not None and also()):
            executor.spin_once(timeout_sec=period_s)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


def run_node(argv: Sequence[str] | None, name: str, make: Callable[[], Node], *,
             executor: Callable[[Node], ExecutorKind] = lambda node: 'single',
             finish: Callable[[Node], None] | None = None,
             failed: Callable[[Node], TrcError | None] | None = None) -> int:
    """The ``main`` of a node executable.

    ``rclpy`` is initialised with :func:`init`; ``make()`` builds the node (a
    :class:`TrcError` there, a bad parameter, or rclpy's refusal of an argument or of a parameter
    it checks itself, is one ``error: NAME: ...`` line and exit 2); the
    node spins on ``executor(node)`` until a signal, or until ``failed(node)`` returns an error
    (then one ``error:`` line and exit 2); ``finish(node)`` runs while the context is still up
    (a monitor publishes what its stream still holds); exit 0 after a signal.
    """
    try:
        stop = init(sys.argv if argv is None else argv)
    except TrcError as err:
        print(f'error: {name}: {err}', file=sys.stderr)
        return 2
    try:
        try:
            node = make()
        except START_ERRORS as err:
            print(f'error: {name}: {start_error_text(err)}', file=sys.stderr)
            return 2
        ex = make_executor(executor(node))
        ex.add_node(node)
        try:
            spin_until_stopped(ex, stop, also=None if failed is None
                               else (lambda: failed(node) is not None))
        finally:
            if finish is not None and rclpy.ok():
                finish(node)
            node.destroy_node()
        failure = None if failed is None else failed(node)
        if failure is not None:
            print(f'error: {name}: {failure}', file=sys.stderr)
            return 2
        return 0
    finally:
        if rclpy.ok():
            rclpy.try_shutdown()
