"""The ``trc`` command line. Each command is a function that returns an exit code.

A command imports only what it uses: the module of the command given is imported on dispatch,
and the others appear in ``trc --help`` by name and help line only (:data:`COMMANDS`), so that
``trc --help`` or ``trc catalog`` does not load scipy, numba, the bag reader or Dask.
"""
from __future__ import annotations

import argparse
import gc
import importlib
import os
import sys
from collections.abc import Iterable, Sequence
from types import ModuleType

from trc_monitor import __version__
from trc_monitor.base.errors import TrcError

#: Command -> (its module in trc_monitor.cli, its help line in ``trc --help``). The help lines
#: are those of the modules' own ``add_parser`` (test/test_cli_startup.py checks they agree).
COMMANDS = {
    'wz': ('wz', 'Sperling W_z of a CSV record (time s, acceleration m/s^2)'),
    'catalog': ('catalog', 'list the vehicles, track systems and lines'),
    'predict': ('predict', 'predicted W_z from the paper model (eq. 14-21)'),
    'simulate': ('simulate', 'full interaction model over a line: prediction table'),
    'replay': ('replay', 'a rosbag2 bag through the monitor: per-segment report'),
    'play': ('bagtools', 'publish a bag into ROS at its recorded pace (+ /clock)'),
    'record': ('bagtools', 'record topics into an MCAP bag'),
    'study': ('study', 'parametric study of the interaction model (Dask)'),
    'fleet': ('fleet', 'many bags into one Parquet dataset (Dask)'),
    'fleet-synth': ('fleet', 'a synthetic fleet from a sample bag'),
    'fleet-report': ('fleet', 'trends, degradation and vehicles of a dataset'),
    'fleet-baseline': ('baseline', "each segment's normal W_z from a fleet dataset"),
    'calibrate': ('calibrate', 'fit the interaction model to measured W_z (Dask)'),
}


#: Commands whose process runs OpenBLAS on one thread, set before numpy is loaded (unless the
#: environment gives a number): ``trc replay`` forks its reading child from a process with no
#: other thread (storage/read_ahead.py), and its core's matrices are below OpenBLAS's threading
#: size.
ONE_BLAS_THREAD = frozenset({'replay'})


def command_module(command: str) -> ModuleType:
    """The module of ``command`` (imported now, not before)."""
    return importlib.import_module(f'trc_monitor.cli.{COMMANDS[command][0]}')


def _parser(load: Iterable[str]) -> argparse.ArgumentParser:
    """The parser with the full sub-parsers of the modules in ``load``, help stubs elsewhere."""
    parser = argparse.ArgumentParser(
        prog='trc', description='Train ride comfort on slab track: measure and predict.')
    parser.add_argument('--version', action='version', version=f'trc_monitor {__version__}')
    sub = parser.add_subparsers(dest='command', required=True)
    wanted = set(load)
    for name, (module, text) in COMMANDS.items():
        if name in sub.choices:                  # added by its module with an earlier command
            continue
        if module in wanted:
            command_module(name).add_parser(sub)
        else:
            sub.add_parser(name, help=text)
    return parser


def build_parser() -> argparse.ArgumentParser:
    """The full parser, every command's module imported (``main`` builds only what it runs)."""
    return _parser(module for module, _ in COMMANDS.values())


def _command_word(words: Sequence[str]) -> str | None:
    # the top-level parser has no option that takes a value: the first word is the command
    first = next((w for w in words if not w.startswith('-')), None)
    return first if first in COMMANDS else None


def one_blas_thread(command: str | None) -> None:
    """For the commands of :data:`ONE_BLAS_THREAD`: OpenBLAS on one thread, unless numpy is
    loaded already (then it is too late) or the environment gives a number (an empty value is
    no number: OpenBLAS ignores it)."""
    if command in ONE_BLAS_THREAD and 'numpy' not in sys.modules:
        if not os.environ.get('OPENBLAS_NUM_THREADS', '').strip():
            os.environ['OPENBLAS_NUM_THREADS'] = '1'


def main(argv: Sequence[str] | None = None, *, freeze_imports: bool = False) -> int:
    """Run one command; print ``error: ...`` on stderr and return non-zero on bad input.

    With ``freeze_imports`` (the ``trc`` executable, :func:`console`) the objects alive once
    the command's module is imported (the modules, their functions and classes) are moved out
    of the garbage collector's reach (:func:`gc.freeze`): its full collections during the
    command and the one at the interpreter's exit then skip them. They are freed as before; only a
    reference cycle made by the imports is never collected. A caller that runs several
    commands in one process (the tests) leaves it off.
    """
    words = list(sys.argv[1:] if argv is None else argv)
    ros: list[str] = []
    if '--ros-args' in words:                  # rclpy's own arguments (play, record)
        cut = words.index('--ros-args')
        words, ros = words[:cut], words[cut:]
    command = _command_word(words)
    one_blas_thread(command)
    try:
        parser = _parser([COMMANDS[command][0]] if command else [])
        if freeze_imports:
            gc.freeze()
        args = parser.parse_args(words)
        args.ros_args = ros
        return int(command_module(args.command).run(args))
    except TrcError as err:
        text = ' '.join(str(err).split())        # one line, whatever the message holds
        print(f'error: {text}', file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0
    except KeyboardInterrupt:                  # Ctrl-C: one line, the shell's code for SIGINT
        print('error: interrupted', file=sys.stderr)
        return 130


def console() -> int:
    """The ``trc`` executable (setup.py's console script): :func:`main` with ``sys.argv``, the
    imports frozen out of the garbage collector.

    The collection that Python runs as it exits traversed every object of the imports: 28-55
    ms after a ``trc replay``, against 12-18 ms with them frozen (docs/benchmarks.md).
    """
    return main(freeze_imports=True)


if __name__ == '__main__':  # pragma: no cover
    sys.exit(console())
