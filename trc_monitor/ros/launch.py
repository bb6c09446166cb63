"""trc_launch: start the nodes of one of this package's launch files without ROS launch.

ROS launch is not on PyPI, so this is the replacement; it reads the same XML description that
``ros2 launch`` runs (``launch/*.launch.xml``, see :mod:`trc_monitor.ros.launch_file`)::

    trc_launch [--launch NAME] [--params-file F] [--processes] [NODE ...]

``--launch`` names the launch file (default ``comfort_monitor``; ``comfort_monitor_sim`` adds
``interaction_sim``), found in the checkout's ``launch/`` or an install's
``share/trc_monitor/launch``. NODE restricts the start to some of its nodes. ``--params-file``
sets the launch argument ``params_file``. In one process (the default) every node runs on one
EventsExecutor; with ``--processes`` each runs as its own executable, child of this one, found
where colcon installs them (``lib/trc_monitor/``) or beside the Python interpreter (a venv), and
a signal to the launcher stops them all.
"""
from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from types import FrameType

from trc_monitor.base.errors import TrcError
from trc_monitor.ros.entry import asked_to_stop
from trc_monitor.ros.launch_file import PACKAGE, LaunchNode, find_launch_file, read_launch_file


def _monitor() -> type:
    from trc_monitor.ros.comfort_monitor import ComfortMonitor
    return ComfortMonitor


def _sim() -> type:
    from trc_monitor.ros.interaction_sim import InteractionSim
    return InteractionSim


#: executable -> factory of its node class (imported lazily), for the one-process mode
IN_PROCESS: dict[str, Callable[[], type]] = {'comfort_monitor': _monitor,
                                             'interaction_sim': _sim}


def parse(argv: Sequence[str]) -> argparse.Namespace:
    """The arguments of ``trc_launch``."""
    p = argparse.ArgumentParser(prog='trc_launch', description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('nodes', nargs='*', metavar='NODE',
                   help='nodes of the launch file to start (default: all)')
    p.add_argument('--launch', default='comfort_monitor',
                   help='launch file: a name in launch/ or a path (default: comfort_monitor)')
    p.add_argument('--params-file', help='the launch argument params_file')
    p.add_argument('--processes', action='store_true', help='one child process per node')
    return p.parse_args(argv)


def find_executable(name: str) -> Path:
    """The executable ``name`` of this package: beside the running script, in
    ``lib/trc_monitor/`` of every prefix (colcon), beside the interpreter (venv), on PATH."""
    prefixes = [sys.prefix] + [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(
        os.pathsep) if p]
    candidates = [Path(sys.argv[0]).resolve().parent / name]
    candidates += [Path(p) / 'lib' / PACKAGE / name for p in prefixes]
    candidates.append(Path(sys.executable).parent / name)
    for c in candidates:
        if c.is_file() and os.access(c, os.X_OK):
            return c
    found = shutil.which(name)
    if found:
        return Path(found)
    raise TrcError(f'executable {name!r} not found in: '
                   + ', '.join(str(c.parent) for c in candidates) + ' or on PATH')


def _ros_args(node: LaunchNode) -> list[str]:
    args = ['-r', f'__node:={node.name}']
    if node.namespace:
        args += ['-r', f'__ns:={node.namespace}']
    for f in node.params_files:
        args += ['--params-file', str(f)]
    return ['--ros-args', *args]


def exit_code(code: int, *, stopped: bool) -> int:
    """A child's end as the launcher's exit code.

    A child that the launcher stopped and that died of that SIGINT (still starting up, before
    its handler was set: Python's default handler) ended as asked: 0. Another death by signal N
    is ``128 + N``, as a shell reports it (``Popen`` gives ``-N``, which would exit as 256 - N).
    """
    if code == -signal.SIGINT and stopped:
        return 0
    return 128 - code if code < 0 else code


def run_processes(nodes: list[LaunchNode]) -> int:
    """Start each node as its own process and wait; a signal or one exit stops them all.

    The signal handlers are set before the first child starts, so a Ctrl-C while the children
    start stops those already started (none is left running without its launcher); the
    previous handlers are restored at the end.
    """
    try:
        commands = [[str(find_executable(n.executable)), *_ros_args(n)] for n in nodes]
    except TrcError as err:
        print(f'error: {err}', file=sys.stderr)
        return 2
    children: list[subprocess.Popen[bytes]] = []
    stopped: set[int] = set()
    asked: list[int] = []

    def stop(signum: int, frame: FrameType | None) -> None:
        asked.append(signum)
        for c in children:            # a second Ctrl-C is passed on again
            if c.poll() is None:
                c.send_signal(signal.SIGINT)
                stopped.add(c.pid)

    before = {sig: signal.signal(sig, stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    if asked_to_stop():               # Ctrl-C while the launcher started (ros/entry.py)
        asked.append(signal.SIGINT)
    try:
        for command in commands:
            if asked:                 # stopped while starting: start no more
                break
            children.append(subprocess.Popen(command))
        if asked:
            stop(signal.SIGINT, None)  # a child started after the signal
        rc = 0
        while children:
            for c in list(children):
                code = c.poll()
                if code is not None:
                    children.remove(c)
                    rc = rc or exit_code(code, stopped=c.pid in stopped)
                    stop(signal.SIGINT, None)     # one node down: stop the rest
            time.sleep(0.1)
        return rc
    finally:
        for c in children:            # only after an error of this loop itself
            if c.poll() is None:
                c.send_signal(signal.SIGINT)
                try:
                    c.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    c.kill()
                    c.wait()
        for sig, handler in before.items():
            signal.signal(sig, handler)


def run_one_process(nodes: list[LaunchNode]) -> int:
    """Start the nodes in this process on one executor and spin until a signal."""
    missing = [n.executable for n in nodes if n.executable not in IN_PROCESS]
    if missing:
        print(f'error: {missing[0]!r} cannot run in one process; use --processes',
              file=sys.stderr)
        return 2
    import rclpy

    from trc_monitor.ros.spinning import (
        START_ERRORS,
        init,
        make_executor,
        spin_until_stopped,
        start_error_text,
    )

    stop = init(['trc_launch'])
    started = []
    try:
        try:
            for n in nodes:
                started.append(IN_PROCESS[n.executable]()(cli_args=_ros_args(n)))
        except START_ERRORS as err:
            print(f'error: {start_error_text(err)}', file=sys.stderr)
            return 2
        executor = make_executor('events')
        for node in started:
            executor.add_node(node)
        spin_until_stopped(executor, stop)
        return 0
    finally:
        for node in started:
            if rclpy.ok() and hasattr(node, 'shutdown'):
                node.shutdown()
            node.destroy_node()
        rclpy.try_shutdown()


def main(argv: Sequence[str] | None = None) -> int:
    """The ``trc_launch`` executable: 0 after a signal, 2 on a bad launch file or node."""
    args = parse(sys.argv[1:] if argv is None else argv)
    overrides = {'params_file': args.params_file} if args.params_file else {}
    try:
        nodes = read_launch_file(find_launch_file(args.launch), overrides)
    except TrcError as err:
        print(f'error: {err}', file=sys.stderr)
        return 2
    known = [n.name for n in nodes]
    unknown = [n for n in args.nodes if n not in known]
    if unknown:
        print(f'error: unknown node {unknown[0]!r}; known: {", ".join(known)}', file=sys.stderr)
        return 2
    chosen = [n for n in nodes if not args.nodes or n.name in args.nodes]
    if args.processes:
        return run_processes(chosen)
    return run_one_process(chosen)


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
