"""``trc play`` and ``trc record``: bag playback into, and recording from, the ROS graph.

They need rclpy (the ROS 2 wheels of the bootstrap); the other commands do not, so the ROS
modules are imported only when one of these runs. Both accept ``--ros-args ...`` at the end for
rclpy (remapping, ``use_sim_time``).
"""
from __future__ import annotations

import argparse

from trc_monitor.base.errors import InputError
from trc_monitor.base.outputs import writable_dir
from trc_monitor.base.validate import positive
from trc_monitor.ros.entry import asked_to_stop, starting
from trc_monitor.storage.playback import parse_topics


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``trc play`` and ``trc record`` to the ``trc`` sub-command parsers ``sub``."""
    p = sub.add_parser('play', help='publish a bag into ROS at its recorded pace (+ /clock)',
                       description=__doc__)
    p.add_argument('bag', help='bag folder (metadata.yaml) or one .mcap / .db3 file')
    p.add_argument('--rate', type=float, default=1.0, help='pace multiplier (1.0)')
    p.add_argument('--loop', action='store_true', help='start again at the end')
    p.add_argument('--topics', nargs='+', metavar='T', help='only these topics')
    p.add_argument('--clock-hz', type=float, default=100.0, help='/clock rate (100 Hz)')
    p.add_argument('--delay-s', type=float, default=1.0,
                   help='wait this long for subscribers before the first message (1 s)')
    p.add_argument('--wait-for-subscribers', action='store_true',
                   help='first wait (up to 30 s) until every played topic has a subscriber')
    p.set_defaults(command='play')
    r = sub.add_parser('record', help='record topics into an MCAP bag', description=__doc__)
    r.add_argument('out', help='new bag folder')
    r.add_argument('--topics', nargs='+', required=True, metavar='T', help='topics to record')
    r.add_argument('--duration', type=float, default=None, metavar='S',
                   help='stop after S seconds (default: on Ctrl-C / SIGTERM)')
    r.set_defaults(command='record')


def run(args: argparse.Namespace) -> int:
    """Run ``trc play`` or ``trc record``; 0 on success.

    Bad input raises TrcError (``trc`` prints ``error: ...`` and exits 2).
    """
    topics = parse_topics(args.topics)
    if args.command == 'play':
        positive('--rate', args.rate)
        positive('--clock-hz', args.clock_hz)
        if args.delay_s < 0:
            raise InputError(f'--delay-s {args.delay_s!r} must be >= 0')
        with starting():            # a Ctrl-C while rclpy loads is not dropped
            from trc_monitor.ros import bag_player
            if asked_to_stop():
                raise KeyboardInterrupt
            return bag_player.main(['trc'] + args.ros_args, bag=args.bag, topics=topics,
                                   rate=args.rate, loop=args.loop, clock_hz=args.clock_hz,
                                   delay_s=args.delay_s, wait=args.wait_for_subscribers)
    if args.duration is not None:
        positive('--duration', args.duration)
    writable_dir('out', args.out)
    with starting():
        from trc_monitor.ros import bag_recorder
        if asked_to_stop():
            raise KeyboardInterrupt
        return bag_recorder.main(['trc'] + args.ros_args, out=args.out, topics=topics,
                                 duration_s=args.duration)
