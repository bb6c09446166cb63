"""``trc replay BAG``: a recorded bag through the monitor core, at full speed, without ROS.

The monitor settings are those of ``comfort_monitor``: its defaults, then the bag's own
``trc_monitor.*`` custom metadata (line, vehicle, axis mapping, chainage origin), then
``--params`` (the node's ROS parameter file), then the options given here. Topics are found by
type when not named. The report has one line per segment traverse: measured and predicted W_z,
deviation, speed and status, then the alerts raised and anything reading the bag met.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from trc_monitor.app.replay import keep_heap_memory, params_file, replay_bag
from trc_monitor.app.report import blocks_csv, replay_json, segments_csv, text_report
from trc_monitor.base.errors import InputError
from trc_monitor.base.outputs import writable_file
from trc_monitor.storage.reader import DECODERS


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``trc replay`` to the ``trc`` sub-command parsers ``sub``."""
    p = sub.add_parser('replay', help='a rosbag2 bag through the monitor: per-segment report',
                       description=__doc__)
    p.add_argument('bag', help='bag folder, or one .mcap / .db3 file')
    p.add_argument('--line', help='line of config/lines.yaml (default: the bag metadata, '
                   'else isfahan_line1)')
    p.add_argument('--vehicle', help='vehicle of config/vehicles.yaml (paper model)')
    p.add_argument('--imu-topic', help='sensor_msgs/Imu topic (default: the one Imu topic)')
    p.add_argument('--odom-topic', help='nav_msgs/Odometry topic (default: the one Odometry '
                   'topic)')
    p.add_argument('--params', metavar='YAML', help="comfort_monitor's ROS parameter file")
    p.add_argument('--prediction-table', metavar='TABLE', help='use this prediction table '
                   '(from trc simulate) instead of the paper model')
    p.add_argument('--baseline', metavar='BASELINE.json', help='use this fleet baseline '
                   '(from trc fleet-baseline) first; the segments it lacks from '
                   '--fallback')
    p.add_argument('--fallback', metavar='SOURCES', default=None,
                   help="with --baseline: the sources after it (default 'paper_model'; "
                   "e.g. 'table,paper_model')")
    p.add_argument('--vertical-axis', help='signed sensor axis pointing up (+x ... -z)')
    p.add_argument('--lateral-axis', help="signed sensor axis pointing left, or 'none'")
    p.add_argument('--decoder', choices=DECODERS, default='fast',
                   help='fast (bulk, default) or rosbags (per message)')
    p.add_argument('--read-ahead', action=argparse.BooleanOptionalAction, default=True,
                   help='read the bag in a child process on a second core while this one runs '
                   'the monitor (default); used on Linux with two CPUs and no other thread '
                   '(OpenBLAS runs on one unless OPENBLAS_NUM_THREADS says otherwise), else '
                   'one process reads and runs')
    out = p.add_mutually_exclusive_group()
    out.add_argument('--json', action='store_true', help='print the report as JSON')
    out.add_argument('--csv', metavar='OUT', help='write the per-segment table as CSV')
    p.add_argument('--blocks-csv', metavar='OUT', help='write the EN 12299 5 s blocks (C_c per '
                   'axis, N_MV and N_VD every 5 min) as CSV')
    p.add_argument('--plot', metavar='OUT.png', help='draw W_z along the chainage')


def run(args: argparse.Namespace) -> int:
    """Run ``trc replay``; 0 on success (bad input raises TrcError: ``error: ...``, exit 2)."""
    keep_heap_memory()
    for opt in ('csv', 'plot', 'blocks_csv'):
        if getattr(args, opt):
            writable_file(f'--{opt.replace("_", "-")}', getattr(args, opt))
    overrides: dict[str, Any] = {name: getattr(args, name) for name in (
        'line', 'vehicle', 'vertical_axis', 'lateral_axis') if getattr(args, name) is not None}
    # a topic named here or in --params is checked; otherwise the one of its type is used
    overrides.update({name: getattr(args, name) for name in ('imu_topic', 'odom_topic')
                      if getattr(args, name)})
    if args.prediction_table:
        overrides.update(prediction_source='table', prediction_table=args.prediction_table)
    if args.baseline:
        overrides.update(prediction_source='baseline', prediction_baseline=args.baseline)
    if args.fallback is not None:
        overrides['prediction_fallback'] = args.fallback
    elif args.baseline:
        # a --baseline alone keeps a fallback given in --params, else the paper model
        layered = params_file(args.params) if args.params else {}
        overrides['prediction_fallback'] = layered.get('prediction_fallback') or 'paper_model'
    done = replay_bag(args.bag, params_path=args.params, overrides=overrides,
                      decoder=args.decoder, read_ahead=args.read_ahead)
    cfg, res = done.config, done.result
    if args.plot:
        from trc_monitor.app.plot import plot_replay
        alerts = cfg.settings.alerts
        plot_replay(res, args.plot, deviation_warn=alerts.deviation_warn, wz_warn=alerts.wz_warn)
    if args.csv:
        try:
            Path(args.csv).write_text(segments_csv(res), encoding='utf-8')
        except OSError as err:
            raise InputError(f'--csv {args.csv!r}: cannot write: {err}') from err
    if args.blocks_csv:
        try:
            Path(args.blocks_csv).write_text(blocks_csv(res), encoding='utf-8')
        except OSError as err:
            raise InputError(f'--blocks-csv {args.blocks_csv!r}: cannot write: {err}') from err
    if args.json:
        print(json.dumps(replay_json(res), indent=1))
    else:
        print('\n'.join(text_report(res)))
    return 0
