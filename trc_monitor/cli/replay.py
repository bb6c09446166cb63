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

from trc_monitor.app.replay import replay
from trc_monitor.app.report import blocks_csv, replay_json, segments_csv, text_report
from trc_monitor.base.errors import InputError
from trc_monitor.base.outputs import writable_file
from trc_monitor.base.resources import load_yaml
from trc_monitor.monitor.config import PARAMETERS, build_config, make_store
from trc_monitor.storage.reader import DECODERS, bag_values, choose_topic, open_bag
from trc_monitor.storage.records import IMU_TYPE, ODOM_TYPE

NODE = 'comfort_monitor'
#: parameters every ROS 2 node takes, accepted in --params and not used by a replay
ROS_PARAMETERS = ('use_sim_time', 'qos_overrides', 'start_type_description_service')


def add_parser(sub: argparse._SubParsersAction) -> None:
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
    p.add_argument('--vertical-axis', help='signed sensor axis pointing up (+x ... -z)')
    p.add_argument('--lateral-axis', help="signed sensor axis pointing left, or 'none'")
    p.add_argument('--decoder', choices=DECODERS, default='fast',
                   help='fast (bulk, default) or rosbags (per message)')
    out = p.add_mutually_exclusive_group()
    out.add_argument('--json', action='store_true', help='print the report as JSON')
    out.add_argument('--csv', metavar='OUT', help='write the per-segment table as CSV')
    p.add_argument('--blocks-csv', metavar='OUT', help='write the EN 12299 5 s blocks (C_c per '
                   'axis, N_MV and N_VD every 5 min) as CSV')
    p.add_argument('--plot', metavar='OUT.png', help='draw W_z along the chainage')


#: the keys of a ROS parameter file that apply to the node, in the order ROS applies them
NODE_KEYS = ('/**', NODE, f'/{NODE}', f'/**/{NODE}')


def params_file(path: str) -> dict[str, Any]:
    """The ``ros__parameters`` that a ROS parameter file gives ``comfort_monitor``.

    The sections ``/**`` (every node, the shipped files), ``comfort_monitor`` and
    ``/comfort_monitor`` are merged in that order, as rclcpp/rclpy apply them.
    """
    data = load_yaml(Path(path))
    values: dict[str, Any] = {}
    found = False
    for key in NODE_KEYS:
        section = data.get(key) if isinstance(data, dict) else None
        if section is None:
            continue
        params = section.get('ros__parameters') if isinstance(section, dict) else None
        if not isinstance(params, dict):
            raise InputError(f'--params {path!r}: {key}: has no ros__parameters: mapping')
        values.update(params)
        found = True
    if not found:
        raise InputError(f'--params {path!r}: no /**: or {NODE}: section with '
                         'ros__parameters')
    unknown = sorted(str(k) for k in values if k not in PARAMETERS and k not in ROS_PARAMETERS)
    if unknown:
        raise InputError(f'--params {path!r}: unknown parameter {unknown[0]!r} of {NODE} '
                         '(its parameters: trc_monitor/monitor/config.py, docs/monitor.md)')
    return values


def run(args: argparse.Namespace) -> int:
    for opt in ('csv', 'plot', 'blocks_csv'):
        if getattr(args, opt):
            writable_file(f'--{opt.replace("_", "-")}', getattr(args, opt))
    info = open_bag(args.bag)
    values = bag_values(info)
    if args.params:
        values.update(params_file(args.params))
    for opt, name in (('line', 'line'), ('vehicle', 'vehicle'), ('vertical_axis',
                      'vertical_axis'), ('lateral_axis', 'lateral_axis')):
        if getattr(args, opt) is not None:
            values[name] = getattr(args, opt)
    if args.prediction_table:
        values.update(prediction_source='table', prediction_table=args.prediction_table)
    # a topic named here or in --params is checked; otherwise the one of its type is used
    imu = choose_topic(info, args.imu_topic or values.get('imu_topic'), IMU_TYPE, 'IMU')
    odom = choose_topic(info, args.odom_topic or values.get('odom_topic'), ODOM_TYPE,
                        'odometry')
    values.update(imu_topic=imu, odom_topic=odom)
    cfg = build_config({k: v for k, v in values.items() if k in PARAMETERS})
    res = replay(info, cfg, make_store(cfg), imu_topic=imu, odom_topic=odom,
                 decoder=args.decoder)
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
