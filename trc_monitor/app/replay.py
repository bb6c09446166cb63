"""Offline replay: a bag through :class:`~trc_monitor.monitor.core.MonitorCore`, no ROS graph.

The decoded streams are handed to the core in slices of ``slice_s`` of recorded (log) time: in
each slice the odometry first, then the IMU samples. The core's answers depend only on the
stamps (a window takes the last position fix at or before its end; a grid sample waits for the
fix after it; the tracker keeps the fixes a result still to come may read), so this gives the
numbers the live node gives when the same bag is played into it in log-time order, while the
core is called once per slice instead of once per message. Where the order of the two streams
does show (an odometry outage or clock jump, odometry logged late), the slice is cut again so
the core sees the node's order (:mod:`trc_monitor.app.slicing`, :func:`_fed`; docs/bags.md).
"""
from __future__ import annotations

from collections.abc import Generator, Iterator, Mapping
from contextlib import closing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from trc_monitor.app.slicing import NodeOrder, slices
from trc_monitor.base.enums import Decoder
from trc_monitor.base.errors import BagError, InputError
from trc_monitor.base.resources import load_yaml
from trc_monitor.comfort.distance import MAX_FIX_AGE_S, MAX_PENDING_S
from trc_monitor.comfort.iso2631 import Iso2631Result
from trc_monitor.monitor.alerts import Alert
from trc_monitor.monitor.config import (
    PARAMETERS,
    MonitorConfig,
    build_config,
    check_param,
    make_store,
)
from trc_monitor.monitor.core import (
    POSE_LIMIT_M,
    BlockRecord,
    IndexRecord,
    MonitorCore,
    MonitorOutput,
    MonitorSettings,
    SegmentRecord,
)
from trc_monitor.monitor.predictions import PredictionStore
from trc_monitor.monitor.stamps import imu_guard, odom_guard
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

MAX_SLICE_S = 30.0
#: the slices' length [s]: 16 s made ``trc replay`` 1.03-1.25x faster than 8 s (docs/bags.md)
SLICE_S = 16.0
MIN_SLICE_S = 0.001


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


Slices = Generator[Pair | Restart, None, None]


#: a fix whose IMU before it runs this much short of the accumulator's wait past the fix before
#: it keeps its place (a grid period or two, with room to spare); the same margin, with the
#: IMU guard's tolerance, on the age of the fixes the accumulator keeps
PENDING_MARGIN_S = 0.1


def node_order(settings: MonitorSettings) -> NodeOrder:
    """The core's odometry rules a replay's slices follow (:class:`~.slicing.NodeOrder`).

    The age rule judges raw IMU stamps; the accumulator gets grid samples, which the resampler
    releases up to ``reorder_s`` behind the newest raw stamp (and the IMU guard's tolerance is
    ``reorder_s`` and two periods): its margin is that tolerance and ``PENDING_MARGIN_S``.
    """
    guard = odom_guard(settings.odom_timeout_s)
    grid = settings.window.grid
    imu_tol_ns = imu_guard(settings.window.fs_hz, grid.reorder_s, grid.max_gap_s).tolerance_ns
    return NodeOrder(tolerance_ns=guard.tolerance_ns, confirm=guard.confirm,
                     pending_ns=int((MAX_PENDING_S - PENDING_MARGIN_S) * 1e9),
                     speed_limit_mps=settings.speed_limit_mps, pose_limit_m=POSE_LIMIT_M,
                     fix_age_ns=int(round(MAX_FIX_AGE_S * 1e9)),
                     age_margin_ns=int(round(PENDING_MARGIN_S * 1e9)) + imu_tol_ns)


def _sliced(info: BagInfo, imu_topic: str, odom_topic: str, decoder: Decoder, slice_ns: int,
            order: NodeOrder, report: ReadReport, read_ahead: bool) -> Slices:
    def make() -> Slices:
        return slices(read_streams(info, imu_topic, odom_topic, decoder=decoder,
                                   report=report, speculative=True), slice_ns, order)

    if not read_ahead:
        return make()

    def restore(done: ReadReport) -> None:
        vars(report).update(vars(done))

    return ahead.read_ahead(make, what=str(info.path), state=lambda: report, restore=restore)


def _late_fix(imu: ImuArrays, odom: OdomArrays, ahead_ns: int) -> bool:
    """Whether a window this piece completes could need a fix logged after its IMU sample.

    A window ending at ``t1`` (its last grid sample one period before) is completed by the
    first IMU sample stamped ``reorder_s`` past that last sample, and takes the fixes stamped
    at or before ``t1``: a fix matters to it only when an IMU sample logged before the fix is
    stamped at least ``ahead_ns`` (``reorder_s`` less one grid period) after the fix. (At one
    log time, the IMU sample comes first, as the writers order them.)
    """
    if not (imu.stamp_ns.size and odom.stamp_ns.size):
        return False
    before = np.searchsorted(imu.log_ns, odom.log_ns, side='right')
    top = np.maximum.accumulate(imu.stamp_ns)
    newest = top[np.maximum(before - 1, 0)]
    return bool(((before > 0) & (newest - odom.stamp_ns >= ahead_ns)).any())


def _odd_imu(core: MonitorCore, stamps: NDArray[np.int64]) -> tuple[bool, NDArray[np.intp]]:
    """Whether the core's IMU guard holds samples, and the piece's samples that open a
    candidate (farther than its tolerance from the newest stamp before them): a clock jump
    back, confirmed a few samples on, ends the stream there (the samples waiting for a fix
    then have none), so it is decided with the fixes logged before it, as in the node."""
    held, newest, tol = core.imu_stamps()
    if not stamps.size:
        return bool(held), np.empty(0, np.intp)
    first = stamps[:1] if newest is None else np.array([newest], np.int64)
    before = np.maximum.accumulate(np.concatenate((first, stamps)))[:-1]
    return bool(held), np.flatnonzero(np.abs(stamps - before) > tol)


def _fed(core: MonitorCore, imu: ImuArrays, odom: OdomArrays, ahead_ns: int
         ) -> Iterator[MonitorOutput]:
    """One piece of a slice into the core, with the records the live node would give.

    Usually the piece's fixes, then its IMU samples, in two calls. When the odometry lags the
    IMU (:func:`_late_fix`), the node completes a window before some fixes stamped before its
    end have come; when the IMU's stamps jump (:func:`_odd_imu`), it may end its stream before
    some fixes have come. Then the IMU samples go up to each window's due stamp
    (:meth:`MonitorCore.next_due_ns`, the stamp at which the node hands its batch over), up
    to each sample that opens a candidate and one at a time while the guard holds samples,
    each call after the fixes logged before that sample: the node's order, one call per
    window and a few per jump.
    """
    ost, ist = odom.stamp_ns, imu.stamp_ns
    held, odd = _odd_imu(core, ist)
    if not held and not odd.size and not _late_fix(imu, odom, ahead_ns):
        if ost.size:
            yield core.push_odometry_many(ost, speed_mps=odom.speed_mps, pose_x_m=odom.pose_x_m)
        if ist.size:
            yield core.push_imu(ist, imu.accel_mps2)
        return
    ii = oi = 0
    n = ist.size
    stale = False           # the odd samples were found against a newest stamp since replaced
    while ii < n:
        due = core.next_due_ns()
        if due is None or core.imu_stamps()[0]:
            j = ii
            stale = True
        else:
            if stale:       # against the guard's newest now (a jump back may have been taken)
                odd = ii + _odd_imu(core, ist[ii:])[1]
                stale = False
            hit = np.flatnonzero(ist[ii:] >= due)
            j = ii + int(hit[0]) if hit.size else n - 1
            k = int(np.searchsorted(odd, ii, side='left'))
            if k < odd.size and int(odd[k]) <= j:
                j = int(odd[k])
                stale = True
        k = int(np.searchsorted(odom.log_ns, imu.log_ns[j], side='left'))
        if k > oi:
            yield core.push_odometry_many(ost[oi:k], speed_mps=odom.speed_mps[oi:k],
                                          pose_x_m=odom.pose_x_m[oi:k])
            oi = k
        yield core.push_imu(ist[ii:j + 1], imu.accel_mps2[ii:j + 1])
        ii = j + 1
    if oi < ost.size:
        yield core.push_odometry_many(ost[oi:], speed_mps=odom.speed_mps[oi:],
                                      pose_x_m=odom.pose_x_m[oi:])


def replay(info: BagInfo, cfg: MonitorConfig, store: PredictionStore, *, imu_topic: str,
           odom_topic: str, decoder: Decoder = 'fast', slice_s: float = SLICE_S,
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
    if not MIN_SLICE_S <= slice_s <= MAX_SLICE_S:
        raise InputError(f'{slice_s=} must be >= {MIN_SLICE_S:g} and <= {MAX_SLICE_S:g} s')
    report = ReadReport(problems=list(info.notes))
    res = ReplayResult(bag=info.path, line=cfg.line.name, imu_topic=imu_topic,
                       odom_topic=odom_topic, decoder=decoder, report=report)
    grid = cfg.settings.window.grid
    ahead_ns = int(round(grid.reorder_s * 1e9 - grid.period_ns))
    # a child reading ahead starts now: it reads its first slice while the core is built
    stream = _sliced(info, imu_topic, odom_topic, decoder, int(slice_s * 1e9),
                     node_order(cfg.settings), report, read_ahead and ahead.available())
    with closing(stream):               # a child reading ahead is stopped if the core fails
        core = MonitorCore(cfg.settings, cfg.line, store)
        for item in stream:
            if isinstance(item, Restart):   # all so far is void: start again from nothing
                core = MonitorCore(cfg.settings, cfg.line, store)
                res.indices, res.segments, res.alerts, res.blocks = [], [], [], []
                continue
            for out in _fed(core, *item, ahead_ns):
                res.add(out, keep_indices)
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
                      ('stream_holes', 'IMU holes wider than the stamp tolerance (samples '
                       'lost, at most max_gap_s): followed'),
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


#: glibc's mallopt parameters (malloc.h) and the values a replaying process sets
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
HEAP_ARRAYS_BYTES, KEEP_FREED_BYTES = 32 << 20, 128 << 20


def keep_heap_memory() -> bool:
    """Let glibc serve blocks up to 32 MiB from the heap and keep up to 128 MiB freed there.

    For a process that replays bags: ``trc replay``, and a fleet worker before each of its
    tasks (:func:`~trc_monitor.app.fleet.pipeline.process_batch`). A replay allocates and frees
    many numpy arrays of 0.1-1 MiB (slices, chunks, decompressed chunks). By default glibc maps
    such blocks one by one and unmaps them again, or trims the heap, so their pages fault in
    anew each time (about 40 000 page faults in a replay of 1.2 M messages, against 10 000 with
    this; 2 400-3 300 per bag of the fleet benchmark, against none). The memory kept is the
    replay's own high-water mark, one chunk and one slice deep. The setting is the process's
    and stays. True when set; False where there is no glibc ``mallopt``.
    """
    try:
        import ctypes
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError, TypeError):     # no C library by that name, or no mallopt
        return False
    return bool(mallopt(M_MMAP_THRESHOLD, HEAP_ARRAYS_BYTES)
                and mallopt(M_TRIM_THRESHOLD, KEEP_FREED_BYTES))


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
    for key, value in values.items():
        # each value checked before any is used (a topic of 5, a null axis): as the node's
        # parameters are when declared; null is no ROS parameter value
        if key in PARAMETERS:
            try:
                values[key] = check_param(key, value)
            except InputError as err:
                raise InputError(f'--params {path!r}: {err}') from err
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
