"""The monitor's settings: parameter names, defaults, and the typed settings they build.

They are ``comfort_monitor``'s ROS parameters and also what ``trc replay`` and ``trc fleet`` take
(from a bag's metadata, a parameter file or options), so live, replay and fleet run one
configuration. Building :class:`MonitorConfig` is the one validation: the node calls it at
start-up and again on every parameter change, and a change that does not validate is rejected
with its reason. Pure Python (no rclpy).
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, cast, get_args

from trc_monitor.base.enums import Axis, ExecutorKind, LateralAxis
from trc_monitor.base.enums import PredictionSource as S
from trc_monitor.base.errors import CatalogError, InputError
from trc_monitor.base.resources import comfort_defaults
from trc_monitor.base.validate import choice, count, positive
from trc_monitor.catalog.lines import DEFAULT_LINE, Line, get_line
from trc_monitor.catalog.vehicles import DEFAULT_VEHICLE, Vehicle, get_vehicle
from trc_monitor.comfort.resample import GridSettings
from trc_monitor.comfort.rolling import WindowSettings
from trc_monitor.monitor.alerts import AlertSettings
from trc_monitor.monitor.axes import AxisMap
from trc_monitor.monitor.core import (
    ACCEL_LIMIT_MAX_MPS2,
    ACCEL_LIMIT_MPS2,
    SPEED_LIMIT_MAX_MPS,
    SPEED_LIMIT_MPS,
    MonitorSettings,
)
from trc_monitor.monitor.position import CHAINAGE_SOURCES, PositionSettings
from trc_monitor.monitor.predictions import PredictionStore
from trc_monitor.prediction.baseline import read_baseline
from trc_monitor.prediction.refit import load_refit
from trc_monitor.prediction.table import read_prediction_table

PREDICTION_SOURCES = tuple(s.label for s in (S.PAPER_MODEL, S.REFIT, S.TABLE, S.BASELINE,
                                              S.NONE))
AXIS_CHOICES: tuple[Axis, ...] = get_args(Axis)
Number = int | float


@dataclass(frozen=True, kw_only=True)
class Param:
    """One parameter: default, meaning, whether it may change at run time, and its bounds.

    ``low`` and ``high`` are inclusive (they become the ROS descriptor's range); ``choices``
    lists the allowed values of a string or integer. ``kind`` is the type the value must have
    (an integer is accepted for a float and converted). A default of None is taken from
    config/comfort.yaml. ``nan_ok``: NaN is allowed besides the range (it means "unset").
    """

    default: Any
    text: str
    dynamic: bool = False
    low: Number | None = None
    high: Number | None = None
    choices: tuple[Any, ...] = ()
    kind: type = float
    nan_ok: bool = False

    def describe(self) -> str:
        """The description with its bounds, as ``ros2 param describe`` shows it."""
        extra = ''
        if self.nan_ok:
            extra = ', or NaN'
        if self.choices:
            extra = ' (one of: ' + ', '.join(str(c) for c in self.choices) + ')'
        elif self.low is not None and self.high is not None:
            extra = f' (range {self.low:g} to {self.high:g}{extra})'
        return self.text + extra


def _p(default: Any, text: str, dynamic: bool = False, *, low: Number | None = None,
       high: Number | None = None, choices: tuple[Any, ...] = (), nan_ok: bool = False
       ) -> Param:
    kind = float if default is None else type(default)
    return Param(default=default, text=text, dynamic=dynamic, low=low, high=high,
                 choices=choices, kind=kind, nan_ok=nan_ok)


#: name -> Param: the one table of the node's parameters, their bounds and choices
PARAMETERS: dict[str, Param] = {
    'imu_topic': _p('imu/data', 'sensor_msgs/Imu topic of the carbody accelerometer'),
    'odom_topic': _p('odom', 'nav_msgs/Odometry topic: twist.linear.x is the forward speed'),
    'prediction_topic': _p('trc/segment_prediction', 'SegmentPrediction input'),
    'line': _p(DEFAULT_LINE, 'line of config/lines.yaml the train runs on'),
    'vehicle': _p(DEFAULT_VEHICLE, 'vehicle of config/vehicles.yaml (paper model)'),
    'prediction_source': _p('paper_model', 'where predictions come from',
                            choices=PREDICTION_SOURCES),
    'prediction_table': _p('', 'prediction table file (with prediction_source table)'),
    'prediction_model': _p('', 'refit.json of trc study (with prediction_source refit)'),
    'prediction_baseline': _p('', 'baseline.json of trc fleet-baseline (with baseline in the '
                              'chain)'),
    'prediction_fallback': _p('', 'comma-separated sources that answer the segments the '
                              'prediction_source does not, in order, e.g. table,paper_model'),
    'vehicle_id': _p('', 'this train, for its vehicle effect in a baseline (unknown or empty: '
                     'the fleet average)'),
    'vertical_axis': _p('+z', 'signed sensor axis pointing up', choices=AXIS_CHOICES),
    'lateral_axis': _p('+y', 'signed sensor axis pointing left, or none',
                       choices=get_args(LateralAxis)),
    'gravity_mps2': _p(9.80665, 'gravity removed from the vertical axis [m/s^2]; 0: the '
                       'sensor removes it', low=0.0, high=10.0),
    'accel_limit_mps2': _p(ACCEL_LIMIT_MPS2, 'a sample with |a| beyond this on any axis is '
                           'dropped and counted [m/s^2]; default 16 g', low=1.0,
                           high=ACCEL_LIMIT_MAX_MPS2),
    'speed_limit_mps': _p(SPEED_LIMIT_MPS, 'odometry |speed| beyond this is dropped and '
                          'counted [m/s]', low=1.0, high=SPEED_LIMIT_MAX_MPS),
    'grid_rate_hz': _p(640.0, 'resampling grid rate [Hz]', low=60.0, high=10000.0),
    'window_s': _p(None, 'rolling window [s] (default: config/comfort.yaml)',
                   low=2.0, high=600.0),
    'hop_s': _p(None, 'hop between windows [s] (default: config/comfort.yaml)',
                low=0.01, high=600.0),
    'max_gap_s': _p(None, 'longest hole bridged in a window [s]', low=0.001, high=10.0),
    'restart_gap_s': _p(None, 'a hole longer than this restarts the grid [s]',
                        low=0.001, high=3600.0),
    'reorder_s': _p(0.005, 'how long samples are held for reordering [s] (latency)',
                    low=0.0, high=1.0),
    'chainage_source': _p('pose_x', 'pose_x or speed (integrated twist)',
                          choices=CHAINAGE_SOURCES),
    'start_chainage_m': _p(math.nan, 'chainage at pose x = 0 [m]; NaN: the line start',
                           low=-1e7, high=1e7, nan_ok=True),
    'chainage_direction': _p(1, '1 when chainage grows with pose x / travel, -1 otherwise',
                             choices=(1, -1)),
    'imu_timeout_s': _p(0.5, 'IMU silence that makes /diagnostics STALE [s]', True,
                        low=0.01, high=3600.0),
    'odom_timeout_s': _p(1.0, 'odometry silence that makes /diagnostics STALE [s]', True,
                         low=0.01, high=3600.0),
    'diagnostics_period_s': _p(1.0, 'period of /diagnostics [s]', low=0.01, high=3600.0),
    'imu_batch': _p(32, 'most IMU messages per core call; a window flushes at once',
                    low=1, high=10000),
    'raw_imu': _p(True, 'decode Imu from its CDR bytes (cheaper than message objects)'),
    'executor': _p('events', 'events (EventsExecutor) or single (SingleThreadedExecutor)',
                   choices=get_args(ExecutorKind)),
    'wz_warn': _p(2.5, 'W_z WARN limit (paper: moderately comfortable below 2.5)', True,
                  low=0.01, high=10.0),
    'wz_error': _p(4.5, 'W_z ERROR limit (Sperling: 4.5 not acceptable)', True,
                   low=0.01, high=10.0),
    'wz_hysteresis': _p(0.2, 'W_z below limit - hysteresis clears [1]', True,
                        low=0.0, high=5.0),
    'raise_windows': _p(0, 'consecutive windows to raise; 0: window_s / hop_s + 1',
                        low=0, high=10000),
    'clear_windows': _p(0, 'consecutive windows to clear; 0: as raise_windows',
                        low=0, high=10000),
    'deviation_warn': _p(0.20, 'measured / predicted - 1 that warns, per segment', True,
                         low=0.01, high=10.0),
    'deviation_error': _p(0.40, 'measured / predicted - 1 that is an error, per segment', True,
                          low=0.01, high=10.0),
    'deviation_hysteresis': _p(0.05, 'deviation below the margin - this clears', True,
                               low=0.0, high=1.0),
    'deviation_z_warn': _p(3.0, 'ln(measured / predicted) / spread that warns, against a '
                           'baseline', True, low=0.5, high=100.0),
    'deviation_z_error': _p(5.0, 'ln(measured / predicted) / spread that is an error, against '
                            'a baseline', True, low=0.5, high=100.0),
    'deviation_z_hysteresis': _p(0.5, 'z below the limit - this clears', True,
                                 low=0.0, high=10.0),
    'deviation_min_ratio': _p(0.05, 'against a baseline, also measured / predicted - 1 at '
                              'least this to alert', True, low=0.0, high=10.0),
    'gravity_tolerance_mps2': _p(2.0, 'vertical mean off zero that is a sensor fault [m/s^2]',
                                 True, low=0.01, high=20.0),
    'flatline_std_mps2': _p(1e-3, 'vertical std below this is a stuck sensor [m/s^2]', True,
                            low=1e-9, high=1.0),
}

_KIND_TEXT = {float: 'a number', int: 'an integer', str: 'a string', bool: 'true or false'}


def check_param(name: str, value: Any) -> Any:
    """``value`` checked against PARAMETERS[name] (type, range, choices), an int made float.

    Raises :class:`InputError` naming the parameter and the bad value.
    """
    spec = PARAMETERS.get(name)
    if spec is None:
        raise InputError(f'unknown parameter {name!r}')
    v: Any = value
    if spec.kind is float and isinstance(v, int) and not isinstance(v, bool):
        v = float(v)
    kind: Any = spec.kind
    if not isinstance(v, kind) or (kind is int and isinstance(v, bool)):
        if (kind is int and isinstance(v, float) and abs(v) >= 2.0**63
                and spec.low is not None and spec.high is not None):
            # a whole number beyond int64 that a YAML or ROS parser read as a double
            raise InputError(f'{name}={value!r} must be an integer within [{spec.low:g}, '
                             f'{spec.high:g}] (a number this large was read as a float)')
        raise InputError(f'{name}={value!r} must be {_KIND_TEXT[spec.kind]}')
    if spec.choices and v not in spec.choices:
        raise InputError(f'{name}={value!r} must be one of '
                         + ', '.join(repr(c) for c in spec.choices))
    if spec.low is not None and spec.high is not None:
        num = float(v)                     # int or float here (a str has no range)
        if spec.nan_ok and math.isnan(num):
            return v
        if not spec.low <= num <= spec.high:
            raise InputError(f'{name}={value!r} must be within [{spec.low:g}, '
                             f'{spec.high:g}]')
    return v


@dataclass(frozen=True, kw_only=True)
class MonitorConfig:
    """Everything the monitor runs with, validated: :func:`build_config` makes it.

    Attributes
    ----------
    settings : MonitorSettings
        The core's settings (window, axes, position, alerts, timeouts, input ranges).
    line : Line
        The line the train runs on (its segments and chainage).
    vehicle : Vehicle or None
        The vehicle of the paper model or a refit; None for the other sources.
    prediction_source : str
        ``'paper_model'``, ``'refit'``, ``'table'`` or ``'none'``.
    prediction_table, prediction_model : str
        The table file and the refit.json, when that source is chosen.
    imu_topic, odom_topic, prediction_topic : str
        The input topics.
    diagnostics_period_s : float
        Period of ``/diagnostics`` [s].
    imu_batch : int
        Most IMU messages handed to the core in one call.
    raw_imu : bool
        Decode Imu messages from their CDR bytes.
    executor : str
        ``'events'`` or ``'single'``.
    """

    settings: MonitorSettings
    line: Line
    vehicle: Vehicle | None
    prediction_source: str
    prediction_table: str
    prediction_model: str
    prediction_baseline: str
    #: the sources in the order they are asked (prediction_source, then prediction_fallback)
    prediction_chain: tuple[str, ...]
    vehicle_id: str
    imu_topic: str
    odom_topic: str
    prediction_topic: str
    diagnostics_period_s: float
    imu_batch: int
    raw_imu: bool
    executor: ExecutorKind


def _bool(name: str, v: Any) -> bool:
    if not isinstance(v, bool):
        raise InputError(f'{name}={v!r} must be true or false')
    return v


def _topic(name: str, v: Any) -> str:
    if not isinstance(v, str) or not v.strip() or ' ' in v:
        raise InputError(f'{name}={v!r} must be a topic name')
    return v


def build_config(values: Mapping[str, Any]) -> MonitorConfig:
    """Validate parameter values (defaults for the missing ones) into a MonitorConfig."""
    unknown = sorted(set(values) - set(PARAMETERS))
    if unknown:
        raise InputError(f'unknown parameter {unknown[0]!r}')
    p = {k: values.get(k, spec.default) for k, spec in PARAMETERS.items()}
    p = {k: v if v is None else check_param(k, v) for k, v in p.items()}
    conf = comfort_defaults()
    for key in ('window_s', 'hop_s', 'max_gap_s', 'restart_gap_s'):
        if p[key] is not None:
            conf[key] = p[key]
    window = WindowSettings(grid=GridSettings(fs_hz=p['grid_rate_hz'], max_gap_s=conf['max_gap_s'],
                                              restart_gap_s=conf['restart_gap_s'],
                                              reorder_s=p['reorder_s']),
                            window_s=conf['window_s'], hop_s=conf['hop_s'])
    auto = int(round(window.window_s / window.hop_s)) + 1
    raise_w = count('raise_windows', p['raise_windows'], 0) or auto
    clear_w = count('clear_windows', p['clear_windows'], 0) or raise_w
    alerts = AlertSettings(
        wz_warn=p['wz_warn'], wz_error=p['wz_error'], wz_hysteresis=p['wz_hysteresis'],
        raise_windows=raise_w, clear_windows=clear_w, deviation_warn=p['deviation_warn'],
        deviation_error=p['deviation_error'], deviation_hysteresis=p['deviation_hysteresis'],
        deviation_z_warn=p['deviation_z_warn'], deviation_z_error=p['deviation_z_error'],
        deviation_z_hysteresis=p['deviation_z_hysteresis'],
        deviation_min_ratio=p['deviation_min_ratio'],
        gravity_tolerance_mps2=p['gravity_tolerance_mps2'],
        flatline_std_mps2=p['flatline_std_mps2'])
    line = get_line(p['line'])
    start = p['start_chainage_m']
    if not isinstance(start, (int, float)) or isinstance(start, bool):
        raise InputError(f'start_chainage_m={start!r} must be a number')
    position = PositionSettings(source=p['chainage_source'],
                                start_chainage_m=line.start_m if math.isnan(start) else start,
                                direction=p['chainage_direction'])
    axes = AxisMap(vertical=p['vertical_axis'], lateral=p['lateral_axis'],
                   gravity_mps2=p['gravity_mps2'])
    settings = MonitorSettings(window=window, axes=axes, position=position, alerts=alerts,
                               imu_timeout_s=p['imu_timeout_s'],
                               odom_timeout_s=p['odom_timeout_s'],
                               accel_limit_mps2=p['accel_limit_mps2'],
                               speed_limit_mps=p['speed_limit_mps'])
    source = choice('prediction_source', p['prediction_source'], PREDICTION_SOURCES)
    chain = prediction_chain(source, p['prediction_fallback'])
    if 'table' in chain and not p['prediction_table']:
        raise InputError("prediction source 'table' needs prediction_table, a file")
    if 'refit' in chain and not p['prediction_model']:
        raise InputError("prediction source 'refit' needs prediction_model, a refit.json")
    if 'baseline' in chain and not p['prediction_baseline']:
        raise InputError("prediction source 'baseline' needs prediction_baseline, a "
                         'baseline.json of trc fleet-baseline')
    vehicle = (get_vehicle(p['vehicle']) if {'paper_model', 'refit'} & set(chain) else None)
    return MonitorConfig(
        settings=settings, line=line, vehicle=vehicle, prediction_source=source,
        prediction_table=p['prediction_table'], prediction_model=p['prediction_model'],
        prediction_baseline=p['prediction_baseline'], prediction_chain=chain,
        vehicle_id=p['vehicle_id'],
        imu_topic=_topic('imu_topic', p['imu_topic']),
        odom_topic=_topic('odom_topic', p['odom_topic']),
        prediction_topic=_topic('prediction_topic', p['prediction_topic']),
        diagnostics_period_s=positive('diagnostics_period_s', p['diagnostics_period_s']),
        imu_batch=count('imu_batch', p['imu_batch'], 1), raw_imu=_bool('raw_imu', p['raw_imu']),
        executor=cast(ExecutorKind, choice('executor', p['executor'], get_args(ExecutorKind))))


def prediction_chain(source: str, fallback: str) -> tuple[str, ...]:
    """``prediction_source`` then the comma-separated ``prediction_fallback``, checked: known
    sources, none twice, not both paper_model and refit (they answer every segment), and
    'none' only alone."""
    rest = tuple(w.strip() for w in fallback.split(',') if w.strip())
    chain = (source,) + rest
    for w in rest:
        if w not in PREDICTION_SOURCES or w == 'none':
            raise InputError(f'prediction_fallback={fallback!r}: {w!r} must be one of '
                             + ', '.join(repr(c) for c in PREDICTION_SOURCES if c != 'none'))
    if source == 'none' and rest:
        raise InputError(f"prediction_source='none' takes no prediction_fallback ({fallback!r})")
    if len(set(chain)) != len(chain):
        raise InputError(f'prediction_fallback={fallback!r} repeats a source of the chain '
                         f'{",".join(chain)}')
    if {'paper_model', 'refit'} <= set(chain):
        raise InputError(f'the chain {",".join(chain)} names both paper_model and refit: they '
                         'answer every segment, keep one')
    return chain if source != 'none' else ()


def make_store(cfg: MonitorConfig, *, problems: list[str] | None = None) -> PredictionStore:
    """The prediction store ``cfg`` asks for: its chain of sources, applied last-first so the
    first one answers wherever it can.

    ``problems``: when given, a baseline that cannot be used (another line, a newer schema, a
    bad spread, an empty segment) is appended to it as one message and the rest of the chain
    answers (the node keeps running); without it the error is raised.
    """
    store = PredictionStore(cfg.line)
    for source in reversed(cfg.prediction_chain):
        if source == 'paper_model' and cfg.vehicle is not None:
            store.use_paper_model(cfg.vehicle)
        elif source == 'refit' and cfg.vehicle is not None:
            m = load_refit(cfg.prediction_model)
            store.use_paper_model(cfg.vehicle, model=m.predict, version=m.version,
                                  source=S.REFIT)
        elif source == 'table':
            store.load_table(read_prediction_table(cfg.prediction_table))
        elif source == 'baseline':
            try:
                base = read_baseline(cfg.prediction_baseline, line=cfg.line.name)
            except CatalogError as err:
                if problems is None:
                    raise
                problems.append(f'baseline not used, the fallback answers: {err}')
                continue
            store.load_baseline(base, vehicle_id=cfg.vehicle_id)
    return store
