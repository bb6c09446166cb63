"""interaction_sim: the offline interaction model as a node, publishing SegmentPrediction.

It computes the prediction table of ``line`` x ``vehicle`` x ``speeds_kmh`` with the full model
(:func:`trc_monitor.app.simulate.simulate_table`, in a worker thread so that the executor and
every node on it keep running meanwhile) or reads ``table``, a file written by ``trc simulate``,
or ``baseline``, a file of ``trc fleet-baseline`` (its curves for ``vehicle_id``, with source
``SOURCE_BASELINE`` and the spread in ``wz_std``).
It then publishes one SegmentPrediction per segment on ``prediction_topic`` with TRANSIENT_LOCAL
durability, and keeps spinning, so a comfort_monitor started later still receives them.
"""
from __future__ import annotations

import sys
import threading
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from trc_monitor_msgs.msg import SegmentPrediction

from trc_monitor.app.simulate import SimulationCancelled, simulate_table
from trc_monitor.base.errors import InputError, TrcError
from trc_monitor.base.limits import SIM_MAX_SEEDS
from trc_monitor.catalog.lines import DEFAULT_LINE, Line, get_line
from trc_monitor.catalog.vehicles import DEFAULT_VEHICLE, Vehicle, get_vehicle
from trc_monitor.monitor.predictions import SOURCE_CODES, SOURCE_TABLE
from trc_monitor.prediction.baseline import baseline_table, read_baseline
from trc_monitor.prediction.table import (
    PredictionTable,
    read_prediction_table,
    table_from_rows,
)
from trc_monitor.ros.comfort_monitor import LATCHED_QOS
from trc_monitor.ros.spinning import run_node

PARAMETERS: dict[str, tuple[Any, str]] = {
    'line': (DEFAULT_LINE, 'line of config/lines.yaml'),
    'vehicle': (DEFAULT_VEHICLE, 'vehicle of config/vehicles.yaml'),
    'speeds_kmh': ([30.0, 50.0], 'speeds to simulate [km/h]'),
    'seeds': (3, 'random profiles per segment x speed'),
    'table': ('', 'publish this prediction table instead of simulating'),
    'baseline': ('', 'publish this fleet baseline (trc fleet-baseline) instead of simulating'),
    'vehicle_id': ('', 'with baseline: the train whose vehicle effect is applied'),
    'prediction_topic': ('trc/segment_prediction', 'SegmentPrediction output'),
}


def table_messages(table: PredictionTable, line_name: str) -> list[SegmentPrediction]:
    """One SegmentPrediction per segment of the line that the table has a curve for."""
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
    """Publishes the prediction table of a line, simulated or read, latched per segment.

    The parameters are checked and a ``table`` file is read in the constructor (a bad one
    raises :class:`~trc_monitor.base.errors.TrcError` there). A simulation runs in a worker
    thread started by the constructor, so the executor that spins this node, and every other
    node on it (``trc_launch`` puts the monitor beside it), keeps serving callbacks while it
    runs; a timer on the executor publishes the table once it is ready. :meth:`destroy_node`
    asks the worker to stop before its next run.

    Attributes
    ----------
    messages : list of SegmentPrediction
        What was published (empty until the table is ready).
    error : TrcError or None
        Why the simulation failed, once it has.
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('interaction_sim', **kwargs)
        for name, (default, text) in PARAMETERS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=text,
                                                                      read_only=True))
        p = {n: self.get_parameter(n).value for n in PARAMETERS}
        self._line = p['line']
        self.pub = self.create_publisher(SegmentPrediction, p['prediction_topic'], LATCHED_QOS)
        self.messages: list[SegmentPrediction] = []
        self.error: TrcError | None = None
        self._cancel = threading.Event()
        self._lock = threading.Lock()
        self._table: PredictionTable | None = None
        self._worker: threading.Thread | None = None
        if p['baseline']:
            self._table = baseline_table(read_baseline(p['baseline'], line=p['line']),
                                         vehicle_id=p['vehicle_id'])
        elif p['table']:
            self._table = read_prediction_table(p['table'])
        else:
            seeds = int(p['seeds'])
            if not 1 <= seeds <= SIM_MAX_SEEDS:
                raise InputError(f'seeds={seeds!r} must be in [1, {SIM_MAX_SEEDS}]')
            line, vehicle = get_line(p['line']), get_vehicle(p['vehicle'])
            speeds = [float(v) for v in p['speeds_kmh']]
            self._worker = threading.Thread(target=self._simulate, name='interaction_sim',
                                            args=(line, vehicle, speeds, seeds), daemon=True)
            self._worker.start()
        self._timer = self.create_timer(0.05, self._publish_when_ready)
        self._publish_when_ready()

    def _simulate(self, line: Line, vehicle: Vehicle, speeds: list[float], seeds: int) -> None:
        try:
            doc = simulate_table(line=line, vehicle=vehicle, speeds_kmh=speeds, seeds=seeds,
                                 progress=self._progress, cancel=self._cancel)
            table = table_from_rows(doc)
        except SimulationCancelled:
            return
        except TrcError as err:
            with self._lock:
                self.error = err
            return
        with self._lock:
            self._table = table

    def _publish_when_ready(self) -> None:
        with self._lock:
            table, self._table, error = self._table, None, self.error
        if error is not None:
            self.get_logger().error(f'simulation failed: {error}')
            self._timer.cancel()
        if table is None:
            return
        self._timer.cancel()
        self.messages = table_messages(table, self._line)
        for m in self.messages:
            m.header.stamp = self.get_clock().now().to_msg()
            self.pub.publish(m)
        self.get_logger().info(f'published {len(self.messages)} segment predictions')

    @property
    def simulating(self) -> bool:
        """True while the worker thread is simulating."""
        return self._worker is not None and self._worker.is_alive()

    def _progress(self, done: int, total: int, what: str) -> None:
        self.get_logger().info(f'simulating {done}/{total}: {what}')

    def destroy_node(self) -> None:
        """Stop the worker before its next run (it is a daemon: exit does not wait for it)."""
        self._cancel.set()
        super().destroy_node()


def main(argv: list[str] | None = None) -> int:
    """The ``interaction_sim`` executable: exit 0 on a signal, 2 on bad parameters or a failed
    simulation."""
    return run_node(argv, 'interaction_sim', InteractionSim, failed=lambda node: node.error)


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
