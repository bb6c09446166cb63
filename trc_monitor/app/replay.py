"""Offline replay: a bag through :class:`~trc_monitor.monitor.core.MonitorCore`, no ROS graph.

The decoded streams are handed to the core in slices of ``slice_s`` of recorded (log) time: in
each slice the odometry first, then the IMU samples. The core's answers depend only on the
stamps (a window takes the last position fix at or before its end; a grid sample waits for the
fix after it), so this gives the numbers the live node gives when the same bag is played into it
in log-time order, while the core is called once per 8 s of data instead of once per message.
A slice must stay well inside the core's 30 s position history; it is capped at 10 s.
"""
from __future__ import annotations

from collections.abc import Generator, Iterator, Mapping
from contextlib import closing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, overload

import numpy as np

from trc_monitor.base.enums import Decoder
from trc_monitor.base.errors import BagError, InputError
from trc_monitor.base.resources import load_yaml
from trc_monitor.comfort.iso2631 import Iso2631Result
from trc_monitor.monitor.alerts import Alert
from trc_monitor.monitor.config import PARAMETERS, MonitorConfig, build_config, make_store
from trc_monitor.monitor.core import (
    BlockRecord,
    IndexRecord,
    MonitorCore,
    MonitorOutput,
    SegmentRecord,
)
from trc_monitor.monitor.predictions import PredictionStore
from trc_monitor.storage import read_ahead as ahead
from trc_monitor.storage.reader import (
    BagInfo,
    Pair,
    bag_values,
    choose_topic,
    open_bag,
    read_streams,
)
from trc_monitor.storage.records import (
    IMU_TYPE,
    ODOM_TYPE,
    ImuArrays,
    OdomArrays,
    ReadReport,
    Restart,
)

MAX_SLICE_S = 10.0


@dataclass
class ReplayResult:
    """What a replay of one bag produced, and what reading it met.

    Attributes
    ----------
    bag : Path
        The bag replayed.
    line, imu_topic, odom_topic, decoder : str
        The line and the topics the monitor ran on, and the decoder that read them.
    report : ReadReport
        Messages read per topic and every problem met (dropped samples are counted here).
    indices, segments, alerts : list
        The per-window records (unless ``keep_indices`` was false), the per-traverse records and
        the alerts that changed state, in stream order.
    counters : dict of str to int
        The core's counters at the end (:meth:`MonitorCore.counters`).
    """

    bag: Path
    line: str
    imu_topic: str
    odom_topic: str
    decoder: Decoder
    report: ReadReport
    indices: list[IndexRecord] = field(default_factory=list)
    segments: list[SegmentRecord] = field(default_factory=list)
    alerts: list[Alert] = field(default_factory=list)
    counters: dict[str, int] = field(default_factory=dict)
    blocks: list[BlockRecord] = field(default_factory=list)
    """EN 12299 5 s blocks (kept with the windows: ``keep_indices``)."""
    iso2631: dict[str, Iso2631Result | None] = field(default_factory=dict)
    """ISO 2631-1 evaluation of the whole run per direction (MonitorCore.iso2631)."""

    def add(self, out: MonitorOutput, keep_indices: bool) -> None:
        """Append one core call's output (its windows only when ``keep_indices``)."""
        if keep_indices:
            self.indices += out.indices
            self.blocks += out.blocks
        self.segments += out.segments
        self.alerts += out.alerts


def _cat_imu(parts: list[ImuArrays]) -> ImuArrays:
    if len(parts) == 1:
        return parts[0]
    return ImuArrays(log_ns=np.concatenate([p.log_ns for p in parts]),
                     stamp_ns=np.concatenate([p.stamp_ns for p in parts]),
                     accel_mps2=np.concatenate([p.accel_mps2 for p in parts]))


def _cat_odom(parts: list[OdomArrays]) -> OdomArrays:
    if len(parts) == 1:
        return parts[0]
    return OdomArrays(log_ns=np.concatenate([p.log_ns for p in parts]),
                      stamp_ns=np.concatenate([p.stamp_ns for p in parts]),
                      pose_x_m=np.concatenate([p.pose_x_m for p in parts]),
                      speed_mps=np.concatenate([p.speed_mps for p in parts]))


def _cut_imu(a: ImuArrays, n: int) -> tuple[ImuArrays, ImuArrays]:
    return (ImuArrays(log_ns=a.log_ns[:n], stamp_ns=a.stamp_ns[:n], accel_mps2=a.accel_mps2[:n]),
            ImuArrays(log_ns=a.log_ns[n:], stamp_ns=a.stamp_ns[n:], accel_mps2=a.accel_mps2[n:]))


def _cut_odom(a: OdomArrays, n: int) -> tuple[OdomArrays, OdomArrays]:
    return (OdomArrays(log_ns=a.log_ns[:n], stamp_ns=a.stamp_ns[:n], pose_x_m=a.pose_x_m[:n],
                       speed_mps=a.speed_mps[:n]),
            OdomArrays(log_ns=a.log_ns[n:], stamp_ns=a.stamp_ns[n:], pose_x_m=a.pose_x_m[n:],
                       speed_mps=a.speed_mps[n:]))


@overload
def slices(blocks: Iterator[Pair], slice_ns: int) -> Generator[Pair, None, None]:
    ...


@overload
def slices(blocks: Iterator[Pair | Restart], slice_ns: int
           ) -> Generator[Pair | Restart, None, None]:
    ...


def slices(blocks: Iterator[Pair | Restart], slice_ns: int
           ) -> Generator[Pair | Restart, None, None]:
    """Re-cut file-order blocks into consecutive slices of log time ``[T, T + slice_ns)``.

    A :class:`~trc_monitor.storage.records.Restart` drops the blocks not yet cut and is passed
    on: the slices after it start from the stream's new beginning.
    """
    imu: list[ImuArrays] = []
    odom: list[OdomArrays] = []
    edge: int | None = None
    for item in blocks:
        if isinstance(item, Restart):
            imu, odom, edge = [], [], None
            yield item
            continue
        bi, bo = item
        imu.append(bi)
        odom.append(bo)
        logs = [x.log_ns[-1] for x in (bi, bo) if x.log_ns.size]
        if not logs:
            continue
        if edge is None:
            firsts = [x.log_ns[0] for p in (imu, odom) for x in p if x.log_ns.size]
            edge = int(min(firsts)) + slice_ns
        newest = int(max(logs))
        if newest < edge:
            continue
        ai, ao = _cat_imu(imu), _cat_odom(odom)
        while newest >= edge:
            ni = int(np.searchsorted(ai.log_ns, edge, side='left'))
            no = int(np.searchsorted(ao.log_ns, edge, side='left'))
            if ni == 0 and no == 0:               # a hole in the recording: skip it at once
                edge = int(min(x.log_ns[0] for x in (ai, ao) if x.log_ns.size)) + slice_ns
                continue
            si, ai = _cut_imu(ai, ni)
            so, ao = _cut_odom(ao, no)
            yield si, so
            edge += slice_ns
        imu, odom = [ai], [ao]
    if imu:
        yield _cat_imu(imu), _cat_odom(odom)


Slices = Generator[Pair | Restart, None, None]


def _sliced(info: BagInfo, imu_topic: str, odom_topic: str, decoder: Decoder, slice_ns: int,
            report: ReadReport, read_ahead: bool) -> Slices:
    def make() -> Slices:
        return slices(read_streams(info, imu_topic, odom_topic, decoder=decoder,
                                   report=report, speculative=True), slice_ns)

    if not read_ahead:
        return make()

    def restore(done: ReadReport) -> None:
        vars(report).update(vars(done))

    return ahead.read_ahead(make, what=str(info.path), state=lambda: report, restore=restore)


def replay(info: BagInfo, cfg: MonitorConfig, store: PredictionStore, *, imu_topic: str,
           odom_topic: str, decoder: Decoder = 'fast', slice_s: float = 8.0,
           keep_indices: bool = True, read_ahead: bool = False) -> ReplayResult:
    """Run the monitor core over a bag; the per-window, per-segment and alert records.

    With ``read_ahead`` the bag is read and cut into slices by a child process while this one
    runs the core (:mod:`trc_monitor.storage.read_ahead`; only where
    :func:`~trc_monitor.storage.read_ahead.available`). The records are the same either way.

    The bag is read speculatively (:func:`~trc_monitor.storage.reader.read_streams`): a
    sqlite3 file's rows flow from its first block. Where a check fails after that, the stream
    says :class:`~trc_monitor.storage.records.Restart`, and the replay starts again with a new
    core and no records (the reader resets the report and notes why): the result is the one
    of a replay that read the file by SQLite from the start.
    """
    if not 0 < slice_s <= MAX_SLICE_S:
        raise InputError(f'{slice_s=} must be > 0 and <= {MAX_SLICE_S:g} s')
    report = ReadReport(problems=list(info.notes))
    core = MonitorCore(cfg.settings, cfg.line, store)
    res = ReplayResult(bag=info.path, line=cfg.line.name, imu_topic=imu_topic,
                       odom_topic=odom_topic, decoder=decoder, report=report)
    stream = _sliced(info, imu_topic, odom_topic, decoder, int(slice_s * 1e9), report,
                     read_ahead and ahead.available())
    with closing(stream):               # a child reading ahead is stopped if the core fails
        for item in stream:
            if isinstance(item, Restart):   # all so far is void: start again from nothing
                core = MonitorCore(cfg.settings, cfg.line, store)
                res.indices, res.segments, res.alerts, res.blocks = [], [], [], []
                continue
            imu, odom = item
            if odom.stamp_ns.size:
                res.add(core.push_odometry_many(odom.stamp_ns, speed_mps=odom.speed_mps,
                                                pose_x_m=odom.pose_x_m), keep_indices)
            if imu.stamp_ns.size:
                res.add(core.push_imu(imu.stamp_ns, imu.accel_mps2), keep_indices)
    res.add(core.finish(), keep_indices)
    for name in (imu_topic, odom_topic):
        if not report.messages.get(name):
            if name == imu_topic:
                raise BagError(f'{info.path}: IMU topic {imu_topic!r} has no readable messages'
                               + ('; ' + '; '.join(report.problems) if report.problems else ''))
            report.problem(f'odometry topic {odom_topic!r} has no readable messages: no '
                           'chainage, so no segment results')
    res.counters = core.counters()
    res.iso2631 = core.iso2631()
    for key, what in (('late_samples', 'IMU samples stamped earlier than one already used '
                       '(time going backwards): dropped'),
                      ('duplicate_samples', 'IMU samples with a repeated stamp: the first kept'),
                      ('rejected_odometry', 'odometry samples out of order or repeated: '
                       'dropped'),
                      ('nonfinite_samples', 'IMU samples with a non-finite value: dropped'),
                      ('out_of_range_samples', 'IMU samples beyond accel_limit_mps2: dropped'),
                      ('outlier_stamps', 'IMU samples with an outlier stamp (not followed by '
                       'the stream): dropped'),
                      ('clock_jumps_forward', 'IMU clock jumps forward: followed'),
                      ('clock_jumps_back', 'IMU clock jumps back: followed as a new stream'),
                      ('nonfinite_odometry', 'odometry samples with a non-finite value: '
                       'dropped'),
                      ('out_of_range_odometry', 'odometry samples beyond speed_limit_mps or '
                       'the pose range: dropped'),
                      ('odometry_outlier_stamps', 'odometry samples with an outlier stamp: '
                       'dropped'),
                      ('odometry_clock_jumps', 'odometry clock jumps: followed')):
        if res.counters[key]:
            report.problem(f'{res.counters[key]} {what}')
    return res



#: the node's name, whose sections of a ROS parameter file a replay reads
NODE = 'comfort_monitor'
#: the keys of a ROS parameter file that apply to the node, in the order ROS applies them
NODE_KEYS = ('/**', NODE, f'/{NODE}', f'/**/{NODE}')
#: parameters every ROS 2 node takes, accepted in a parameter file and not used by a replay
ROS_PARAMETERS = ('use_sim_time', 'qos_overrides', 'start_type_description_service')


def params_file(path: str) -> dict[str, Any]:
    """The ``ros__parameters`` that a ROS parameter file gives ``comfort_monitor``.

    The sections ``/**`` (every node, the shipped files), ``comfort_monitor`` and
    ``/comfort_monitor`` are merged in that order, as rclcpp/rclpy apply them.

    Raises
    ------
    InputError
        A file without such a section, a section without ``ros__parameters``, or an unknown
        parameter (named).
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


@dataclass(frozen=True, kw_only=True)
class BagReplay:
    """A bag replayed with the settings it was given.

    Attributes
    ----------
    info : BagInfo
        The bag as opened.
    config : MonitorConfig
        The monitor configuration the settings built.
    result : ReplayResult
        What the replay produced.
    """

    info: BagInfo
    config: MonitorConfig
    result: ReplayResult


def bag_settings(info: BagInfo, *, defaults: Mapping[str, Any] | None = None,
                 params: Mapping[str, Any] | None = None,
                 overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The monitor parameters of a replay, each layer over the one before it.

    Node defaults (:data:`~trc_monitor.monitor.config.PARAMETERS`) < ``defaults`` (a caller's
    fallbacks, such as a default line) < the bag's ``trc_monitor.*`` metadata < ``params`` (a
    parameter file) < ``overrides`` (command options, a fleet's line). The IMU and odometry
    topics are the ones named, checked against the bag, or else the one topic of each type.
    Keys that are no parameter of the node (ROS's own, such as ``use_sim_time``) are left out.
    """
    values: dict[str, Any] = dict(defaults or {})
    values.update(bag_values(info))
    values.update(params or {})
    values.update(overrides or {})
    imu = choose_topic(info, values.get('imu_topic'), IMU_TYPE, 'IMU')
    odom = choose_topic(info, values.get('odom_topic'), ODOM_TYPE, 'odometry')
    values.update(imu_topic=imu, odom_topic=odom)
    return {k: v for k, v in values.items() if k in PARAMETERS}


def replay_bag(bag: str | Path | BagInfo, *, defaults: Mapping[str, Any] | None = None,
               params: Mapping[str, Any] | None = None, params_path: str | None = None,
               overrides: Mapping[str, Any] | None = None, decoder: Decoder = 'fast',
               keep_indices: bool = True, read_ahead: bool = False) -> BagReplay:
    """Replay a bag the way ``trc replay``, the fleet pipeline and calibration all do.

    Parameters
    ----------
    bag : str, Path or BagInfo
        The bag folder or file, or a bag already opened.
    defaults, params, overrides : mapping, optional
        Parameter layers, lowest first (see :func:`bag_settings`).
    params_path : str, optional
        A ROS parameter file (:func:`params_file`); its values go under ``params``.
    decoder : {'fast', 'rosbags'}
        The message decoder (:data:`~trc_monitor.storage.reader.DECODERS`).
    keep_indices : bool
        Keep the per-window records (a fleet keeps them; a long study may not).
    read_ahead : bool
        Read the bag in a child process on another core (:func:`replay`); ``trc replay`` does,
        a fleet worker does not (its cores already run a worker each).

    Returns
    -------
    BagReplay
        The bag, the configuration and the result.

    Raises
    ------
    TrcError
        A bag that cannot be read, a bad parameter (named) or a topic that is missing.
    """
    info = bag if isinstance(bag, BagInfo) else open_bag(bag)
    layered = dict(params_file(params_path)) if params_path else {}
    layered.update(params or {})
    values = bag_settings(info, defaults=defaults, params=layered, overrides=overrides)
    cfg = build_config(values)
    res = replay(info, cfg, make_store(cfg), imu_topic=values['imu_topic'],
                 odom_topic=values['odom_topic'], decoder=decoder, keep_indices=keep_indices,
                 read_ahead=read_ahead)
    return BagReplay(info=info, config=cfg, result=res)
