"""The ``trc`` command line. Each command is a function that returns an exit code."""
from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from trc_monitor import __version__
from trc_monitor.base.errors import TrcError
from trc_monitor.cli import bagtools, catalog, fleet, predict, replay, simulate, study, wz
from trc_monitor.cli import baseline as baseline_cmd
from trc_monitor.cli import calibrate as calibrate_cmd

COMMANDS = {'wz': wz, 'catalog': catalog, 'predict': predict, 'simulate': simulate,
            'replay': replay, 'play': bagtools, 'record': bagtools,
            'study': study, 'fleet': fleet, 'fleet-synth': fleet,
            'fleet-report': fleet, 'fleet-baseline': baseline_cmd,
            'calibrate': calibrate_cmd}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='trc', description='Train ride comfort on slab track: measure and predict.')
    parser.add_argument('--version', action='version', version=f'trc_monitor {__version__}')
    sub = parser.add_subparsers(dest='command', required=True)
    for mod in dict.fromkeys(COMMANDS.values()):
        mod.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; print ``error: ...`` on stderr and return non-zero on bad input."""
    words = list(sys.argv[1:] if argv is None else argv)
    ros: list[str] = []
    if '--ros-args' in words:                  # rclpy's own arguments (play, record)
        cut = words.index('--ros-args')
        words, ros = words[:cut], words[cut:]
    args = build_parser().parse_args(words)
    args.ros_args = ros
    try:
        return int(COMMANDS[args.command].run(args))
    except TrcError as err:
        text = ' '.join(str(err).split())        # one line, whatever the message holds
        print(f'error: {text}', file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
