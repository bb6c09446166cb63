"""Synthetic fleets for tests and benchmarks: one sample bag resampled into N trains x M days.

Every (train, day) recording is the base bag's IMU and odometry with:

- its vertical dynamic acceleration (the reading minus its mean) scaled by the train's factor
  (``vehicle_spread``: trains spread evenly over +-spread around 1), a vehicle effect;
- inside each degrading segment, an extra factor ``1 + rate x day`` (a track that worsens by
  ``rate`` per day);
- inside each stepped segment, a factor ``1 + step`` from its first day on (a sudden fault);
- fresh white noise of ``noise_mps2`` on every axis, seeded per recording;
- its stamps moved to ``day`` days and ``train`` hours after the base start.

Each bag carries ``trc_monitor.vehicle_id`` and ``trc_monitor.run_id`` in its metadata, plus the
base bag's axis mapping and line, so ``trc fleet`` needs no mapping file for it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from trc_monitor.base.errors import InputError
from trc_monitor.base.limits import SYNTH_MAX_DEGRADE_PER_DAY, SYNTH_MAX_SEED
from trc_monitor.catalog.lines import DEFAULT_LINE, get_line
from trc_monitor.monitor.axes import parse_axis
from trc_monitor.storage.reader import open_bag, read_streams
from trc_monitor.storage.records import ReadReport
from trc_monitor.storage.writer import Recording, write_recording

DAY_NS = 86_400 * 10**9
HOUR_NS = 3_600 * 10**9


@dataclass(frozen=True, kw_only=True)
class FleetSpec:
    """A synthetic fleet of ``trains`` x ``days`` recordings.

    The spread between vehicles, per-segment degradation (rate per day), extra sensor noise
    [m/s^2] and the random seed.
    """

    trains: int
    days: int
    vehicle_spread: float = 0.10
    degrade: dict[str, float] = field(default_factory=dict)   # segment id -> rate per day
    step: dict[str, tuple[int, float]] = field(default_factory=dict)  # id -> (day, step)
    noise_mps2: float = 0.01
    seed: int = 0

    def __post_init__(self) -> None:
        if self.trains < 1 or self.days < 1:
            raise InputError(f'trains={self.trains} and days={self.days} must be >= 1')
        if not 0 <= self.vehicle_spread < 1:
            raise InputError(f'vehicle_spread={self.vehicle_spread!r} must be in [0, 1)')
        if not 0 <= self.seed <= SYNTH_MAX_SEED:
            raise InputError(f'seed={self.seed!r} must be >= 0 and <= 2**63 - 1')
        for sid, rate in self.degrade.items():
            if not abs(rate) <= SYNTH_MAX_DEGRADE_PER_DAY:          # NaN fails too
                raise InputError(f'degrade {sid}={rate!r} must be a rate per day within '
                                 f'+-{SYNTH_MAX_DEGRADE_PER_DAY:g}')
        for sid, (_day, size) in self.step.items():
            if not math.isfinite(size):
                raise InputError(f'step {sid}: size={size!r} must be finite')

    def vehicle_factor(self, train: int) -> float:
        """The comfort factor of train ``train`` (0-based): from 1 - spread to 1 + spread."""
        if self.trains == 1:
            return 1.0
        return 1.0 + self.vehicle_spread * (2 * train / (self.trains - 1) - 1)


def make_fleet(base: str | Path, out: str | Path, spec: FleetSpec) -> list[Path]:
    """Write ``spec.trains x spec.days`` bags into ``out``; returns their folders."""
    info = open_bag(base)
    parts = list(read_streams(info, '/imu/data', '/odom', report=ReadReport()))
    ti = np.concatenate([p[0].stamp_ns for p in parts])
    acc = np.concatenate([p[0].accel_mps2 for p in parts])
    to = np.concatenate([p[1].stamp_ns for p in parts])
    ox = np.concatenate([p[1].pose_x_m for p in parts])
    ov = np.concatenate([p[1].speed_mps for p in parts])
    axis, _ = parse_axis('vertical_axis', info.custom.get('trc_monitor.vertical_axis', '+z'))
    line = get_line(info.custom.get('trc_monitor.line', DEFAULT_LINE))
    start = float(info.custom.get('trc_monitor.start_chainage_m', line.start_m))
    chain = start + np.interp(ti.astype(float), to.astype(float), ox)
    seg_of = {s.segment_id: (s.start_m, s.end_m) for s in line.segments}
    for sid in spec.degrade:
        if sid not in seg_of:
            raise InputError(f'--degrade: {sid!r} is not a segment of {line.name}')
    for sid, (_, size) in spec.step.items():
        if sid not in seg_of:
            raise InputError(f'--step: {sid!r} is not a segment of {line.name}')
        if not -1 < size < 100:
            raise InputError(f'--step: {sid}: {size=!r} must be in (-1, 100)')
    mean = acc[:, axis].mean()
    out_dir = Path(out)
    paths = []
    for day in range(spec.days):
        for train in range(spec.trains):
            rng = np.random.default_rng([spec.seed, day, train])
            factor = np.full(ti.size, spec.vehicle_factor(train))
            for sid, rate in spec.degrade.items():
                a, b = seg_of[sid]
                factor[(chain >= a) & (chain < b)] *= 1.0 + rate * day
            for sid, (first, size) in spec.step.items():
                if day >= first:
                    a, b = seg_of[sid]
                    factor[(chain >= a) & (chain < b)] *= 1.0 + size
            a2 = acc.copy()
            a2[:, axis] = mean + factor * (acc[:, axis] - mean)
            a2 += rng.normal(0.0, spec.noise_mps2, a2.shape)
            shift = day * DAY_NS + train * HOUR_NS
            custom = {k: v for k, v in info.custom.items() if k.startswith('trc_monitor.')}
            custom.update({'trc_monitor.vehicle_id': f'train{train:02d}',
                           'trc_monitor.run_id': f'day{day:02d}-train{train:02d}',
                           'trc_monitor.synthetic': 'true: trc fleet-synth from '
                           f'{Path(base).name}'})
            rec = Recording(imu_stamp_ns=ti + shift, accel_mps2=a2, odom_stamp_ns=to + shift,
                            pose_x_m=ox, speed_mps=ov, custom=custom)
            paths.append(write_recording(out_dir / f'day{day:02d}_train{train:02d}', rec))
    return paths
