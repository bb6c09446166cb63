"""comfort_monitor: the live node. It declares parameters, converts messages, calls MonitorCore.

Run: ``comfort_monitor --ros-args --params-file config/comfort_monitor.yaml``.
"""
from __future__ import annotations

import sys
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from sensor_msgs.msg import Imu
from trc_monitor_msgs.msg import ComfortAlert, ComfortIndex, SegmentComfort, SegmentPrediction

from trc_monitor.errors import TrcError
from trc_monitor.io.imu_cdr import decode_imu
from trc_monitor.monitor.config import PARAMETERS, build_config, make_store
from trc_monitor.monitor.core import MonitorCore, MonitorOutput
from trc_monitor.monitor.predictions import SOURCE_CODES
from trc_monitor.resources import comfort_defaults
from trc_monitor.ros import convert
from trc_monitor.ros.spinning import init, make_executor, spin_until_stopped

SENSOR_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                        reliability=ReliabilityPolicy.BEST_EFFORT,
                        durability=DurabilityPolicy.VOLATILE)
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
RELIABLE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                          reliability=ReliabilityPolicy.RELIABLE)
MSG_SOURCE = {SegmentPrediction.SOURCE_PAPER_MODEL: 'paper_model',
              SegmentPrediction.SOURCE_TABLE: 'table',
              SegmentPrediction.SOURCE_SIMULATION: 'simulation'}


class ComfortMonitor(Node):
    """The node. Its tests call the callbacks directly; no spinning is needed for the logic."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('comfort_monitor', **kwargs)
        defaults = comfort_defaults()
        for name, (default, text, dynamic) in PARAMETERS.items():
            value = defaults[name] if default is None else default
            self.declare_parameter(name, value, ParameterDescriptor(
                description=text, read_only=not dynamic))
        self.cfg = build_config(self._values())      # raises TrcError: main() reports it
        self.store = make_store(self.cfg)
        self.core = MonitorCore(self.cfg.settings, self.cfg.line, self.store)
        self.add_on_set_parameters_callback(self._on_set)
        self._frame_id = ''
        self._batch_t: list[int] = []
        self._batch_a: list[tuple[float, float, float]] = []
        self._due_ns = 0          # an IMU stamp at or after this completes a window
        self.pub_index = self.create_publisher(ComfortIndex, 'trc/comfort_index', RELIABLE_QOS)
        self.pub_segment = self.create_publisher(SegmentComfort, 'trc/segment_comfort',
                                                 RELIABLE_QOS)
        self.pub_alert = self.create_publisher(ComfortAlert, 'trc/alerts', LATCHED_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        if self.cfg.raw_imu:
            self.create_subscription(Imu, self.cfg.imu_topic, self.on_imu_raw, SENSOR_QOS,
                                     raw=True)
        else:
            self.create_subscription(Imu, self.cfg.imu_topic, self.on_imu, SENSOR_QOS)
        self.bad_imu_messages = 0
        self.create_subscription(Odometry, self.cfg.odom_topic, self.on_odom, SENSOR_QOS)
        self.create_subscription(SegmentPrediction, self.cfg.prediction_topic,
                                 self.on_prediction, LATCHED_QOS)
        self.create_timer(self.cfg.diagnostics_period_s, self.publish_diagnostics)

    def _values(self) -> dict[str, Any]:
        return {name: self.get_parameter(name).value for name in PARAMETERS}

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        values = self._values()
        values.update({p.name: p.value for p in params})
        try:
            cfg = build_config(values)
        except TrcError as err:
            return SetParametersResult(successful=False, reason=str(err))
        self.cfg = cfg
        self.core.settings = cfg.settings
        self.core.alerts.s = cfg.settings.alerts
        return SetParametersResult(successful=True)

    # -- inputs -----------------------------------------------------------------------------
    def now_ns(self) -> int:
        return int(self.get_clock().now().nanoseconds)

    def on_imu(self, msg: Imu) -> None:
        a = msg.linear_acceleration
        self._add(convert.stamp_ns(msg.header.stamp), a.x, a.y, a.z, msg.header.frame_id)

    def _add(self, t_ns: int, ax: float, ay: float, az: float, frame_id: str) -> None:
        """Batch one sample; hand the batch over when it is full or completes a window."""
        self._batch_t.append(t_ns)
        self._batch_a.append((ax, ay, az))
        self._frame_id = frame_id
        if len(self._batch_t) >= self.cfg.imu_batch or t_ns >= self._due_ns:
            self.flush_imu()

    def on_imu_raw(self, buf: bytes) -> None:
        try:
            t_ns, ax, ay, az, frame = decode_imu(buf)
        except TrcError as err:
            self.bad_imu_messages += 1
            self.get_logger().warning(f'Imu message dropped: {err}', throttle_duration_sec=5.0)
            return
        self._add(t_ns, ax, ay, az, frame)

    def flush_imu(self) -> None:
        if not self._batch_t:
            return
        t, a = np.array(self._batch_t, dtype=np.int64), np.array(self._batch_a)
        self._batch_t, self._batch_a = [], []
        self.core.note_receipt('imu', self.now_ns(), int(t.size))
        self.publish(self.core.push_imu(t, a))
        due = self.core.next_due_ns()
        self._due_ns = due if due is not None else 0

    def on_odom(self, msg: Odometry) -> None:
        self.flush_imu()    # keep the order in which the data arrived
        self.core.note_receipt('odom', self.now_ns())
        self.publish(self.core.push_odometry(convert.stamp_ns(msg.header.stamp),
                                             speed_mps=msg.twist.twist.linear.x,
                                             pose_x_m=msg.pose.pose.position.x))

    def on_prediction(self, msg: SegmentPrediction) -> None:
        if msg.line and msg.line != self.cfg.line.name:
            return
        try:
            curve = convert.prediction_curve(msg)
        except TrcError as err:
            self.get_logger().warning(f'SegmentPrediction for {msg.segment_id!r} rejected: {err}')
            return
        source = SOURCE_CODES.get(MSG_SOURCE.get(msg.source, 'simulation'), 3)
        if not self.store.set_curve(msg.segment_id, curve, source=source,
                                    version=msg.model_version, extrapolated=msg.extrapolated):
            self.get_logger().warning(f'SegmentPrediction for unknown segment '
                                      f'{msg.segment_id!r} of line {self.cfg.line.name!r}')

    # -- outputs ----------------------------------------------------------------------------
    def publish(self, out: MonitorOutput) -> None:
        line = self.cfg.line.name
        for r in out.indices:
            self.pub_index.publish(convert.index_msg(r, frame_id=self._frame_id, line=line))
        for s in out.segments:
            self.pub_segment.publish(convert.segment_msg(s, line=line))
        for a in out.alerts:
            self.pub_alert.publish(convert.alert_msg(a, line=line))

    def publish_diagnostics(self) -> None:
        self.flush_imu()          # a stream that stops leaves no sample waiting in the batch
        now = self.now_ns()
        reports = self.core.diagnostics(now, period_s=self.cfg.diagnostics_period_s,
                                        bad_imu_messages=self.bad_imu_messages)
        self.pub_diag.publish(convert.diagnostics_msg(
            reports, now_ns=now, node_name=self.get_fully_qualified_name(),
            hardware_id=self._frame_id or 'imu'))

    def shutdown(self) -> None:
        self.flush_imu()
        self.publish(self.core.finish())


def main(argv: list[str] | None = None) -> int:
    args = sys.argv if argv is None else argv
    stop = init(args)
    try:
        try:
            node = ComfortMonitor()
        except TrcError as err:
            print(f'error: comfort_monitor: {err}', file=sys.stderr)
            return 2
        executor = make_executor(node.cfg.executor)
        executor.add_node(node)
        try:
            spin_until_stopped(executor, stop)
        finally:
            if rclpy.ok():
                node.shutdown()     # publish what the stream still held
            node.destroy_node()
        return 0
    finally:
        if rclpy.ok():
            rclpy.try_shutdown()


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
