"""trc_launch: start the monitor (and the other nodes of this package) without ROS launch.

ROS launch is not on PyPI, so this is the replacement::

    trc_launch [--params-file F] [--processes] [NODE ...]

NODE is one of :data:`NODES` (default: ``comfort_monitor``). In one process (the default) every
node runs on one EventsExecutor; with ``--processes`` each runs as its own console script,
child of this one, and a signal to the launcher stops them all. ``--params-file`` goes to every
node as ``--ros-args --params-file F`` (each node reads its own section).
"""
from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from types import FrameType

#: node name -> (console script, factory of the node class, imported lazily)
NODES: dict[str, tuple[str, Callable[[], type]]] = {}


def _monitor() -> type:
    from trc_monitor.ros.comfort_monitor import ComfortMonitor
    return ComfortMonitor


def _sim() -> type:
    from trc_monitor.ros.interaction_sim import InteractionSim
    return InteractionSim


NODES['comfort_monitor'] = ('comfort_monitor', _monitor)
NODES['interaction_sim'] = ('interaction_sim', _sim)


def parse(argv: Sequence[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog='trc_launch', description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('nodes', nargs='*', default=['comfort_monitor'], metavar='NODE',
                   help='nodes to start: ' + ', '.join(NODES))
    p.add_argument('--params-file', help='ROS 2 parameter YAML passed to every node')
    p.add_argument('--processes', action='store_true', help='one child process per node')
    return p.parse_args(argv)


def _ros_args(params_file: str | None) -> list[str]:
    return ['--ros-args', '--params-file', params_file] if params_file else []


def run_processes(names: list[str], params_file: str | None) -> int:
    bindir = Path(sys.executable).parent
    children = [subprocess.Popen([str(bindir / NODES[n][0]), *_ros_args(params_file)])
                for n in names]

    def stop(signum: int, frame: FrameType | None) -> None:
        for c in children:
            if c.poll() is None:
                c.send_signal(signal.SIGINT)

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    rc = 0
    while children:
        for c in list(children):
            code = c.poll()
            if code is not None:
                children.remove(c)
                rc = rc or code
                stop(signal.SIGINT, None)     # one node down: stop the rest
        time.sleep(0.1)
    return rc


def run_one_process(names: list[str], params_file: str | None) -> int:
    import rclpy

    from trc_monitor.errors import TrcError
    from trc_monitor.ros.spinning import init, make_executor, spin_until_stopped

    stop = init(['trc_launch', *_ros_args(params_file)])
    nodes = []
    try:
        try:
            nodes = [NODES[n][1]()() for n in names]
        except TrcError as err:
            print(f'error: {err}', file=sys.stderr)
            return 2
        executor = make_executor('events')
        for node in nodes:
            executor.add_node(node)
        spin_until_stopped(executor, stop)
        return 0
    finally:
        for node in nodes:
            if rclpy.ok() and hasattr(node, 'shutdown'):
                node.shutdown()
            node.destroy_node()
        rclpy.try_shutdown()


def main(argv: Sequence[str] | None = None) -> int:
    args = parse(sys.argv[1:] if argv is None else argv)
    unknown = [n for n in args.nodes if n not in NODES]
    if unknown:
        print(f'error: unknown node {unknown[0]!r}; known: {", ".join(NODES)}', file=sys.stderr)
        return 2
    if args.processes:
        return run_processes(args.nodes, args.params_file)
    return run_one_process(args.nodes, args.params_file)


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
