"""What both comfort monitor nodes share: parameters, the core, the callbacks and the outputs.

:class:`MonitorIO` is mixed into a ``Node`` (``comfort_monitor``) or a ``LifecycleNode``
(``managed_comfort_monitor``). It declares the parameters of ``PARAMETERS`` with their ranges
and choices, builds the configuration and the core, converts messages and calls the core. The
node decides when: the plain node at once, the managed one on its transitions.
"""
from __future__ import annotations

from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from sensor_msgs.msg import Imu
from trc_monitor_msgs.msg import (
    ComfortAlert,
    ComfortBlock,
    ComfortIndex,
    SegmentComfort,
    SegmentPrediction,
)

from trc_monitor.base.enums import PredictionSource
from trc_monitor.base.errors import TrcError
from trc_monitor.base.resources import comfort_defaults
from trc_monitor.monitor.config import (
    PARAMETERS,
    MonitorConfig,
    Param,
    build_config,
    check_param,
    make_store,
)
from trc_monitor.monitor.core import MonitorCore, MonitorOutput
from trc_monitor.monitor.predictions import SOURCE_CODES, PredictionStore
from trc_monitor.ros import convert
from trc_monitor.storage.cdr import decode_imu, decode_odometry

SENSOR_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                        reliability=ReliabilityPolicy.BEST_EFFORT,
                        durability=DurabilityPolicy.VOLATILE)
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
RELIABLE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                          reliability=ReliabilityPolicy.RELIABLE)
MSG_SOURCE = {int(s): s.label for s in PredictionSource}


def descriptor(name: str, spec: Param) -> ParameterDescriptor:
    """The ROS descriptor of one parameter: its description, range and read-only flag."""
    d = ParameterDescriptor(name=name, description=spec.describe(), read_only=not spec.dynamic)
    values = spec.choices if spec.kind is int and spec.choices else ()
    if values:
        lo, hi = min(values), max(values)
        step = hi - lo if len(values) == 2 else 1
        d.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=step)]
    elif spec.low is not None and spec.high is not None and not spec.nan_ok:
        if spec.kind is int:
            d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                            step=1)]
        else:
            d.floating_point_range = [FloatingPointRange(
                from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
    return d


class MonitorIO:
    """The shared part of the comfort monitor nodes (a mixin for ``Node``/``LifecycleNode``).

    The host node provides ``declare_parameter``, ``get_parameter``, ``get_logger``,
    ``get_clock``, ``add_on_set_parameters_callback`` and ``_parameter_overrides`` (rclpy).
    Publishers ``pub_index``, ``pub_block``, ``pub_segment``, ``pub_alert`` and ``pub_diag``
    are made by the node (:meth:`make_publishers` with its factory).
    """

    cfg: MonitorConfig
    store: PredictionStore
    core: MonitorCore
    pub_index: Any
    pub_block: Any
    pub_segment: Any
    pub_alert: Any
    pub_diag: Any

    # -- parameters -------------------------------------------------------------------------
    def declare_monitor_parameters(self) -> None:
        """Declare every parameter with its descriptor; a bad override raises InputError.

        An override of the wrong type would make rclpy raise a traceback from
        ``declare_parameter``: each override is checked (an integer for a float is converted)
        before it is declared, so a bad one is one error naming it.
        """
        node: Any = self
        overrides = node._parameter_overrides
        for name in PARAMETERS:
            if name in overrides:
                value = check_param(name, overrides[name].value)
                overrides[name] = Parameter(name, value=value)
        defaults = comfort_defaults()
        for name, spec in PARAMETERS.items():
            value = defaults[name] if spec.default is None else spec.default
            node.declare_parameter(name, value, descriptor(name, spec))
        node.add_pre_set_parameters_callback(self._pre_set)
        node.add_on_set_parameters_callback(self._on_set)

    def _pre_set(self, params: list[Parameter]) -> list[Parameter]:
        """An integer given for a float parameter becomes that float (as at start-up)."""
        out = []
        for p in params:
            spec = PARAMETERS.get(p.name)
            if (spec is not None and spec.kind is float
                    and p.type_ == Parameter.Type.INTEGER):
                p = Parameter(p.name, value=float(p.value))
            out.append(p)
        return out

    def _apply_descriptor(self, parameter: Parameter, descriptor: Any = None,
                          check_read_only: bool = True) -> SetParametersResult:
        """rclpy's type, range and read-only check, its refusal naming the parameter.

        (rclpy's "Wrong parameter type" reason does not say which parameter it was.)
        """
        result: SetParametersResult = super()._apply_descriptor(  # type: ignore[misc]
            parameter, descriptor, check_read_only)
        if result.successful or 'read-only' in result.reason:
            return result
        if parameter.name in PARAMETERS:
            try:
                check_param(parameter.name, parameter.value)
            except TrcError as err:
                result.reason = str(err)      # our wording: name, value and the bound
        elif result.reason.startswith('Wrong parameter type') and descriptor is not None:
            # rclpy's own (use_sim_time): its reason gives the types as numbers
            want = Parameter.Type(descriptor.type).name.lower()
            got = Parameter.Type(parameter.type_).name.lower()
            result.reason = f'{parameter.name}={parameter.value!r} must be a {want}, not {got}'
        if parameter.name not in result.reason:
            result.reason = f'{parameter.name}={parameter.value!r}: {result.reason}'
        return result

    def parameter_values(self) -> dict[str, Any]:
        """The current value of every parameter of the table."""
        node: Any = self
        return {name: node.get_parameter(name).value for name in PARAMETERS}

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        values = self.parameter_values()
        try:
            for p in params:
                if p.name in PARAMETERS:
                    values[p.name] = check_param(p.name, p.value)
            cfg = build_config(values)
        except TrcError as err:
            return SetParametersResult(successful=False, reason=str(err))
        if getattr(self, 'core', None) is not None:
            self.cfg = cfg
            self.core.apply_dynamic_settings(cfg.settings)
        return SetParametersResult(successful=True)

    # -- set-up -----------------------------------------------------------------------------
    def build_monitor(self) -> None:
        """Configuration, prediction store and core from the parameters (raises TrcError)."""
        cfg = build_config(self.parameter_values())
        problems: list[str] = []
        store = make_store(cfg, problems=problems)
        for text in problems:               # a bad baseline: one error, the fallback answers
            node: Any = self
            node.get_logger().error(text)
        self.cfg, self.store = cfg, store
        self.core = MonitorCore(cfg.settings, cfg.line, store)
        self._frame_id = ''
        self._frame_seen = False    # the first Imu's frame_id is no change
        self._batch_t: list[int] = []
        self._batch_a: list[tuple[float, float, float]] = []
        self._due_ns = 0          # an IMU stamp at or after this completes a window
        self.bad_imu_messages = 0
        self.bad_odometry_messages = 0
        self.imu_frame_changes = 0

    def make_publishers(self, create: Any) -> None:
        """The five outputs, made by ``create(type, topic, qos)`` (plain or lifecycle)."""
        self.pub_index = create(ComfortIndex, 'trc/comfort_index', RELIABLE_QOS)
        self.pub_block = create(ComfortBlock, 'trc/comfort_block', RELIABLE_QOS)
        self.pub_segment = create(SegmentComfort, 'trc/segment_comfort', RELIABLE_QOS)
        self.pub_alert = create(ComfortAlert, 'trc/alerts', LATCHED_QOS)
        self.pub_diag = create(DiagnosticArray, '/diagnostics', 10)

    def make_subscriptions(self) -> list[Any]:
        """The three inputs and the diagnostics timer; returned so a node can destroy them."""
        node: Any = self
        cfg = self.cfg
        if cfg.raw_imu:
            imu = node.create_subscription(Imu, cfg.imu_topic, self.on_imu_raw, SENSOR_QOS,
                                           raw=True)
        else:
            imu = node.create_subscription(Imu, cfg.imu_topic, self.on_imu, SENSOR_QOS)
        return [imu,
                node.create_subscription(Odometry, cfg.odom_topic, self.on_odom_raw,
                                         SENSOR_QOS, raw=True),
                node.create_subscription(SegmentPrediction, cfg.prediction_topic,
                                         self.on_prediction, LATCHED_QOS)]

    # -- inputs -----------------------------------------------------------------------------
    def now_ns(self) -> int:
        """The node clock's time [ns] (receipt times for the diagnostics only)."""
        node: Any = self
        return int(node.get_clock().now().nanoseconds)

    def on_imu(self, msg: Imu) -> None:
        """An Imu message in (batched)."""
        a = msg.linear_acceleration
        self._add(convert.stamp_ns(msg.header.stamp), a.x, a.y, a.z, msg.header.frame_id)

    def _add(self, t_ns: int, ax: float, ay: float, az: float, frame_id: str) -> None:
        """Batch one sample; hand the batch over when it is full or completes a window."""
        self._batch_t.append(t_ns)
        self._batch_a.append((ax, ay, az))
        if frame_id != self._frame_id or not self._frame_seen:
            if self._frame_seen:   # a second sensor on the topic, or one re-configured
                self.imu_frame_changes += 1
                node: Any = self
                node.get_logger().warning(
                    f'Imu frame_id changed from {self._frame_id!r} to {frame_id!r}: the '
                    'windows take the samples of both', throttle_duration_sec=5.0)
            self._frame_id, self._frame_seen = frame_id, True
        if len(self._batch_t) >= self.cfg.imu_batch or t_ns >= self._due_ns:
            self.flush_imu()

    def on_imu_raw(self, buf: bytes) -> None:
        """An Imu message as CDR bytes in (batched); an undecodable one is counted."""
        try:
            t_ns, ax, ay, az, frame = decode_imu(buf)
        except TrcError as err:
            self.bad_imu_messages += 1
            node: Any = self
            node.get_logger().warning(f'Imu message dropped: {err}', throttle_duration_sec=5.0)
            return
        self._add(t_ns, ax, ay, az, frame)

    def flush_imu(self) -> None:
        """Hand the batched IMU samples to the core and publish what they complete."""
        if not self._batch_t:
            return
        t, a = np.array(self._batch_t, dtype=np.int64), np.array(self._batch_a)
        self._batch_t, self._batch_a = [], []
        self.core.note_receipt('imu', self.now_ns(), int(t.size))
        self.publish(self.core.push_imu(t, a))
        due = self.core.next_due_ns()
        self._due_ns = due if due is not None else 0

    def on_odom(self, msg: Odometry) -> None:
        """An Odometry message in (after the IMU samples that arrived before it)."""
        self._odom(convert.stamp_ns(msg.header.stamp), msg.pose.pose.position.x,
                   msg.twist.twist.linear.x)

    def on_odom_raw(self, buf: bytes) -> None:
        """An Odometry message as CDR bytes in (the subscription's path: rclpy drops a message
        it cannot deserialize without telling the node); an undecodable one is counted."""
        try:
            t_ns, x, v = decode_odometry(buf)
        except TrcError as err:
            self.bad_odometry_messages += 1
            node: Any = self
            node.get_logger().warning(f'Odometry message dropped: {err}',
                                      throttle_duration_sec=5.0)
            return
        self._odom(t_ns, x, v)

    def _odom(self, t_ns: int, pose_x_m: float, speed_mps: float) -> None:
        self.flush_imu()    # keep the order in which the data arrived
        self.core.note_receipt('odom', self.now_ns())
        self.publish(self.core.push_odometry(t_ns, speed_mps=speed_mps, pose_x_m=pose_x_m))

    def on_prediction(self, msg: SegmentPrediction) -> None:
        """A SegmentPrediction of this line in: its curve goes into the store."""
        node: Any = self
        if msg.line and msg.line != self.cfg.line.name:
            return
        try:
            curve = convert.prediction_curve(msg)
        except TrcError as err:
            node.get_logger().warning(f'SegmentPrediction for {msg.segment_id!r} rejected: {err}')
            return
        source = SOURCE_CODES.get(MSG_SOURCE.get(msg.source, 'simulation'),
                                  int(PredictionSource.SIMULATION))
        if not self.store.set_curve(msg.segment_id, curve, source=source,
                                    version=msg.model_version, extrapolated=msg.extrapolated):
            node.get_logger().warning(f'SegmentPrediction for unknown segment '
                                      f'{msg.segment_id!r} of line {self.cfg.line.name!r}')

    # -- outputs ----------------------------------------------------------------------------
    def publish(self, out: MonitorOutput) -> None:
        """Publish a core output: windows, traverses and alerts."""
        line = self.cfg.line.name
        for r in out.indices:
            self.pub_index.publish(convert.index_msg(r, frame_id=self._frame_id, line=line))
        for b in out.blocks:
            self.pub_block.publish(convert.block_msg(b, frame_id=self._frame_id, line=line))
        for s in out.segments:
            self.pub_segment.publish(convert.segment_msg(s, line=line))
        for a in out.alerts:
            self.pub_alert.publish(convert.alert_msg(a, line=line))

    def publish_diagnostics(self) -> None:
        """Publish the core's diagnostics (one status per concern) on ``/diagnostics``."""
        node: Any = self
        self.flush_imu()          # a stream that stops leaves no sample waiting in the batch
        now = self.now_ns()
        reports = self.core.diagnostics(now, period_s=self.cfg.diagnostics_period_s,
                                        bad_imu_messages=self.bad_imu_messages,
                                        bad_odometry_messages=self.bad_odometry_messages,
                                        imu_frame_changes=self.imu_frame_changes)
        self.pub_diag.publish(convert.diagnostics_msg(
            reports, now_ns=now, node_name=node.get_fully_qualified_name(),
            hardware_id=self._frame_id or 'imu'))

    def shutdown(self) -> None:
        """Publish what the stream still holds (the last windows and traverse)."""
        self.flush_imu()
        self.publish(self.core.finish())

