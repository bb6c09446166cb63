"""interaction_sim: the offline interaction model as a node, publishing SegmentPrediction.

It computes the prediction table of ``line`` x ``vehicle`` x ``speeds_kmh`` with the full model
(or reads ``table``, a file written by ``trc simulate``, or ``baseline``, a file of ``trc
fleet-baseline``: its curves for ``vehicle_id``, with source ``SOURCE_BASELINE`` and the spread
in ``wz_std``), publishes one SegmentPrediction per
segment on ``prediction_topic`` with TRANSIENT_LOCAL durability, and keeps spinning, so a
comfort_monitor started later still receives them.
"""
from __future__ import annotations

import sys
from typing import Any

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from trc_monitor_msgs.msg import SegmentPrediction

from trc_monitor.base.errors import InputError, TrcError
from trc_monitor.catalog.lines import get_line
from trc_monitor.catalog.vehicles import get_vehicle
from trc_monitor.monitor.predictions import SOURCE_CODES, SOURCE_TABLE
from trc_monitor.prediction.baseline import baseline_table, read_baseline
from trc_monitor.prediction.table import (
    FORMAT,
    PredictionTable,
    read_prediction_table,
    table_from_rows,
)
from trc_monitor.ros.comfort_monitor import LATCHED_QOS
from trc_monitor.ros.spinning import init, make_executor, spin_until_stopped
from trc_monitor.simulation.model import MODEL_VERSION, load_sim_config, simulate_line

PARAMETERS: dict[str, tuple[Any, str]] = {
    'line': ('isfahan_line1', 'line of config/lines.yaml'),
    'vehicle': ('isfahan_metro', 'vehicle of config/vehicles.yaml'),
    'speeds_kmh': ([30.0, 50.0], 'speeds to simulate [km/h]'),
    'seeds': (3, 'random profiles per segment x speed'),
    'table': ('', 'publish this prediction table instead of simulating'),
    'baseline': ('', 'publish this fleet baseline (trc fleet-baseline) instead of simulating'),
    'vehicle_id': ('', 'with baseline: the train whose vehicle effect is applied'),
    'prediction_topic': ('trc/segment_prediction', 'SegmentPrediction output'),
}


def table_messages(table: PredictionTable, line_name: str) -> list[SegmentPrediction]:
    line = get_line(line_name)
    out = []
    for seg in line.segments:
        c = table.curves.get(seg.segment_id)
        if c is None:
            continue
        m = SegmentPrediction()
        m.source = int(SOURCE_CODES.get(table.source, SOURCE_TABLE))
        m.model_version, m.line, m.segment_id = table.model_version, line.name, seg.segment_id
        m.chainage_start_m, m.chainage_end_m = float(seg.start_m), float(seg.end_m)
        m.speed_mps, m.wz_mean = list(c.speed_mps), list(c.wz_mean)
        m.wz_std, m.seeds = list(c.wz_std), [int(s) for s in c.seeds]
        m.extrapolated = False
        out.append(m)
    return out


class InteractionSim(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__('interaction_sim', **kwargs)
        for name, (default, text) in PARAMETERS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=text,
                                                                      read_only=True))
        p = {n: self.get_parameter(n).value for n in PARAMETERS}
        self.pub = self.create_publisher(SegmentPrediction, p['prediction_topic'], LATCHED_QOS)
        if p['baseline']:
            table = baseline_table(read_baseline(p['baseline'], line=p['line']),
                                   vehicle_id=p['vehicle_id'])
        elif p['table']:
            table = read_prediction_table(p['table'])
        else:
            seeds = int(p['seeds'])
            if seeds < 1:
                raise InputError(f'seeds={seeds!r} must be >= 1')
            rows = simulate_line(line=get_line(p['line']), vehicle=get_vehicle(p['vehicle']),
                                 speeds_kmh=[float(v) for v in p['speeds_kmh']], seeds=seeds,
                                 conf=load_sim_config(), progress=self._progress)
            table = table_from_rows({'format': FORMAT, 'source': 'simulation',
                                     'model_version': MODEL_VERSION, 'line': p['line'],
                                     'vehicle': p['vehicle'], 'segments': rows})
        self.messages = table_messages(table, p['line'])
        for m in self.messages:
            m.header.stamp = self.get_clock().now().to_msg()
            self.pub.publish(m)
        self.get_logger().info(f'published {len(self.messages)} segment predictions')

    def _progress(self, done: int, total: int, what: str) -> None:
        self.get_logger().info(f'simulating {done}/{total}: {what}')


def main(argv: list[str] | None = None) -> int:
    stop = init(sys.argv if argv is None else argv)
    try:
        try:
            node = InteractionSim()
        except TrcError as err:
            print(f'error: interaction_sim: {err}', file=sys.stderr)
            return 2
        ex = make_executor('single')
        ex.add_node(node)
        try:
            spin_until_stopped(ex, stop)
        finally:
            node.destroy_node()
        return 0
    finally:
        if rclpy.ok():
            rclpy.try_shutdown()


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
