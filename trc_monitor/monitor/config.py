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
from typing import Any

from trc_monitor._validate import choice, positive
from trc_monitor.catalog.lines import Line, get_line
from trc_monitor.catalog.vehicles import Vehicle, get_vehicle
from trc_monitor.comfort.rolling import WindowSettings
from trc_monitor.errors import InputError
from trc_monitor.monitor.alerts import AlertSettings
from trc_monitor.monitor.axes import AxisMap
from trc_monitor.monitor.core import ACCEL_LIMIT_MPS2, SPEED_LIMIT_MPS, MonitorSettings
from trc_monitor.monitor.position import PositionSettings
from trc_monitor.monitor.predictions import PredictionStore
from trc_monitor.prediction.table import read_prediction_table
from trc_monitor.resources import comfort_defaults

PREDICTION_SOURCES = ('paper_model', 'refit', 'table', 'none')

#: name -> (default, description, changeable at run time)
PARAMETERS: dict[str, tuple[Any, str, bool]] = {
    'imu_topic': ('/imu/data', 'sensor_msgs/Imu topic of the carbody accelerometer', False),
    'odom_topic': ('/odom', 'nav_msgs/Odometry topic: twist.linear.x is the forward speed', False),
    'prediction_topic': ('/trc/segment_prediction', 'SegmentPrediction input', False),
    'line': ('isfahan_line1', 'line of config/lines.yaml the train runs on', False),
    'vehicle': ('isfahan_metro', 'vehicle of config/vehicles.yaml (paper model)', False),
    'prediction_source': ('paper_model', 'paper_model, refit, table or none', False),
    'prediction_table': ('', 'prediction table file (with prediction_source table)', False),
    'prediction_model': ('', 'refit.json of trc study (with prediction_source refit)', False),
    'vertical_axis': ('+z', 'signed sensor axis pointing up: +x -x +y -y +z -z', False),
    'lateral_axis': ('+y', "signed sensor axis pointing left, or 'none'", False),
    'gravity_mps2': (9.80665, 'gravity removed from the vertical axis [m/s^2]', False),
    'accel_limit_mps2': (ACCEL_LIMIT_MPS2, 'a sample with |a| beyond this on any axis is '
                         'dropped and counted [m/s^2]; 16 g, <= 200 g', False),
    'speed_limit_mps': (SPEED_LIMIT_MPS, 'odometry |speed| beyond this is dropped and counted '
                        '[m/s]; <= 200', False),
    'grid_rate_hz': (640.0, 'resampling grid rate [Hz], >= 60', False),
    'window_s': (None, 'rolling window [s] (default: config/comfort.yaml)', False),
    'hop_s': (None, 'hop between windows [s] (default: config/comfort.yaml)', False),
    'max_gap_s': (None, 'longest hole bridged in a window [s]', False),
    'restart_gap_s': (None, 'a hole longer than this restarts the grid [s]', False),
    'reorder_s': (0.005, 'how long samples are held for reordering [s] (latency)', False),
    'chainage_source': ('pose_x', 'pose_x or speed (integrated twist)', False),
    'start_chainage_m': (math.nan, 'chainage at pose x = 0 [m]; NaN: the line start', False),
    'chainage_direction': (1, '1 when chainage grows with pose x / travel, -1 otherwise', False),
    'imu_timeout_s': (0.5, 'IMU silence that makes /diagnostics STALE [s]', True),
    'odom_timeout_s': (1.0, 'odometry silence that makes /diagnostics STALE [s]', True),
    'diagnostics_period_s': (1.0, 'period of /diagnostics [s]', False),
    'imu_batch': (32, 'most IMU messages per core call; a window flushes at once', False),
    'raw_imu': (True, 'decode Imu from its CDR bytes (cheaper than message objects)', False),
    'executor': ('events', 'events (EventsExecutor) or single (SingleThreadedExecutor)', False),
    'wz_warn': (2.5, 'W_z WARN limit (paper: moderately comfortable below 2.5)', True),
    'wz_error': (4.5, 'W_z ERROR limit (Sperling: 4.5 not acceptable)', True),
    'wz_hysteresis': (0.2, 'W_z below limit - hysteresis clears [1]', True),
    'raise_windows': (0, 'consecutive windows to raise; 0: window_s / hop_s + 1', False),
    'clear_windows': (0, 'consecutive windows to clear; 0: as raise_windows', False),
    'deviation_warn': (0.20, 'measured / predicted - 1 that warns, per segment', True),
    'deviation_error': (0.40, 'measured / predicted - 1 that is an error, per segment', True),
    'deviation_hysteresis': (0.05, 'deviation below the margin - this clears', True),
    'gravity_tolerance_mps2': (2.0, 'vertical mean off zero that is a sensor fault [m/s^2]', True),
    'flatline_std_mps2': (1e-3, 'vertical std below this is a stuck sensor [m/s^2]', True),
}


@dataclass(frozen=True, kw_only=True)
class MonitorConfig:
    settings: MonitorSettings
    line: Line
    vehicle: Vehicle | None
    prediction_source: str
    prediction_table: str
    prediction_model: str
    imu_topic: str
    odom_topic: str
    prediction_topic: str
    diagnostics_period_s: float
    imu_batch: int
    raw_imu: bool
    executor: str


def _int(name: str, v: Any, minimum: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
        raise InputError(f'{name}={v!r} must be an integer >= {minimum}')
    return v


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
    p = {k: values.get(k, d) for k, (d, _, _) in PARAMETERS.items()}
    conf = comfort_defaults()
    for key in ('window_s', 'hop_s', 'max_gap_s', 'restart_gap_s'):
        if p[key] is not None:
            conf[key] = p[key]
    window = WindowSettings(fs_hz=p['grid_rate_hz'], window_s=conf['window_s'],
                            hop_s=conf['hop_s'], max_gap_s=conf['max_gap_s'],
                            restart_gap_s=conf['restart_gap_s'], reorder_s=p['reorder_s'])
    auto = int(round(window.window_s / window.hop_s)) + 1
    raise_w = _int('raise_windows', p['raise_windows'], 0) or auto
    clear_w = _int('clear_windows', p['clear_windows'], 0) or raise_w
    alerts = AlertSettings(
        wz_warn=p['wz_warn'], wz_error=p['wz_error'], wz_hysteresis=p['wz_hysteresis'],
        raise_windows=raise_w, clear_windows=clear_w, deviation_warn=p['deviation_warn'],
        deviation_error=p['deviation_error'], deviation_hysteresis=p['deviation_hysteresis'],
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
    if source == 'table' and not p['prediction_table']:
        raise InputError("prediction_source='table' needs prediction_table, a file")
    if source == 'refit' and not p['prediction_model']:
        raise InputError("prediction_source='refit' needs prediction_model, a refit.json")
    vehicle = get_vehicle(p['vehicle']) if source in ('paper_model', 'refit') else None
    return MonitorConfig(
        settings=settings, line=line, vehicle=vehicle, prediction_source=source,
        prediction_table=p['prediction_table'], prediction_model=p['prediction_model'],
        imu_topic=_topic('imu_topic', p['imu_topic']),
        odom_topic=_topic('odom_topic', p['odom_topic']),
        prediction_topic=_topic('prediction_topic', p['prediction_topic']),
        diagnostics_period_s=positive('diagnostics_period_s', p['diagnostics_period_s']),
        imu_batch=_int('imu_batch', p['imu_batch'], 1), raw_imu=_bool('raw_imu', p['raw_imu']),
        executor=choice('executor', p['executor'], ('events', 'single')))


def make_store(cfg: MonitorConfig) -> PredictionStore:
    """The prediction store ``cfg`` asks for: the paper model, a table, or none."""
    store = PredictionStore(cfg.line)
    if cfg.prediction_source == 'paper_model' and cfg.vehicle is not None:
        store.use_paper_model(cfg.vehicle)
    elif cfg.prediction_source == 'refit' and cfg.vehicle is not None:
        from trc_monitor.study.refit_model import load_refit
        m = load_refit(cfg.prediction_model)
        store.use_paper_model(cfg.vehicle, model=m.predict, version=m.version)
    elif cfg.prediction_source == 'table':
        store.load_table(read_prediction_table(cfg.prediction_table))
    return store
