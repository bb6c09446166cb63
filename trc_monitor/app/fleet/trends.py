"""Trends over a fleet dataset: vehicle and track effects, degradation, a maintenance ranking.

The quantity is the ratio of measured to predicted W_z of each complete, valid traverse, r.

**Vehicle and segment effects.** ``ln r = mu + s_segment + v_vehicle + e``, fitted by least
squares with the effects summing to zero. The same segment under several vehicles and the
same vehicle over several segments are what separate the two (with one vehicle only, v is
zero). ``exp(v)`` is a vehicle's factor on W_z, and ``exp(mu + s)`` a segment's level.

**Degradation rule.** Take a segment's vehicle-adjusted ratios, ``ln r - v_vehicle``, in time
order. The segment is flagged when all three hold:

- the Mann-Kendall trend test (Kendall's tau of the values against time) gives a one-sided
  p-value below ``alpha / n_segments``, a Bonferroni bound that holds the fleet-wide false-alarm
  probability at ``alpha``;
- the Theil-Sen slope is positive;
- the rise over the observed span, ``exp(slope x span) - 1``, is at least ``min_rise``, so a
  significant but negligible drift is not a maintenance call.

Its false-alarm rate and its power are measured by ``benchmarks/bench_fleet.py`` on
synthetic fleets without and with an injected degradation (docs/fleet.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from trc_monitor.base.errors import InputError

DAY_NS = 86_400 * 10**9


@dataclass(frozen=True, kw_only=True)
class Traverses:
    """The complete, valid, predicted traverses of a dataset as columns.

    One entry each: line, segment, vehicle, time [ns], segment centre chainage [m], W_z and
    measured / predicted.
    """

    line: np.ndarray
    segment: np.ndarray
    vehicle: np.ndarray
    t_ns: np.ndarray
    chainage_m: np.ndarray        # segment centre
    wz: np.ndarray
    ratio: np.ndarray


def traverse_table(dataset: Path, columns: list[str] | None = None) -> Any:
    """The dataset's traverse table (pyarrow); an empty, damaged or foreign dataset is one
    :class:`InputError` naming it, never a pyarrow traceback."""
    import pyarrow as pa
    import pyarrow.dataset as ds
    path = dataset / 'traverses'
    if not path.is_dir():
        raise InputError(f'{dataset}: no traverses/ folder: is it a trc fleet dataset?')
    need = ['line', 'segment_id', 'vehicle_id', 't_start_ns', 'chainage_start_m',
            'chainage_end_m', 'wz_measured', 'wz_predicted', 'complete', 'valid']
    try:
        d = ds.dataset(path, format='parquet', partitioning='hive')
        if not d.files:
            raise InputError(f'{dataset}: the dataset is empty (no traverse files)')
        missing = [c for c in (columns or need) if c not in d.schema.names]
        if missing:
            raise InputError(f'{dataset}: the traverse files have no column {missing[0]!r}')
        return d.to_table(columns=columns)
    except (pa.ArrowException, OSError) as err:
        raise InputError(f'{dataset}: a damaged or unreadable Parquet file: {err}') from err


def load_traverses(dataset: Path, *, line: str | None = None) -> Traverses:
    """Complete, valid traverses with a prediction, from the dataset's Parquet files."""
    import pyarrow.compute as pc
    t = traverse_table(dataset)
    keep = pc.and_(pc.and_(t['complete'], t['valid']),
                   pc.and_(pc.is_valid(t['wz_measured']), pc.is_valid(t['wz_predicted'])))
    if line is not None:
        keep = pc.and_(keep, pc.equal(t['line'], line))
    t = t.filter(keep)
    if t.num_rows == 0:
        raise InputError(f'{dataset}: no complete traverse with a prediction'
                         + (f' on line {line!r}' if line else ''))
    wz = t['wz_measured'].to_numpy()
    return Traverses(line=np.array(t['line'].to_pylist()),
                     segment=np.array(t['segment_id'].to_pylist()),
                     vehicle=np.array(t['vehicle_id'].to_pylist()),
                     t_ns=t['t_start_ns'].to_numpy(),
                     chainage_m=0.5 * (t['chainage_start_m'].to_numpy()
                                       + t['chainage_end_m'].to_numpy()),
                     wz=wz, ratio=wz / t['wz_predicted'].to_numpy())


@dataclass(frozen=True, kw_only=True)
class Effects:
    """The fitted log-ratio model: overall ``mu``, and the effect of each segment and vehicle."""

    mu: float
    segment: dict[str, float]
    vehicle: dict[str, float]


def fit_effects(tr: Traverses) -> Effects:
    """The two-way additive model of ln r (module docstring), least squares."""
    segs, si = np.unique(tr.segment, return_inverse=True)
    vehs, vi = np.unique(tr.vehicle, return_inverse=True)
    y = np.log(tr.ratio)
    n, ns, nv = y.size, segs.size, vehs.size
    x = np.zeros((n + 2, 1 + ns + nv))
    x[:n, 0] = 1.0
    x[np.arange(n), 1 + si] = 1.0
    x[np.arange(n), 1 + ns + vi] = 1.0
    x[n, 1:1 + ns] = 1.0                      # sum-to-zero constraints, as rows
    x[n + 1, 1 + ns:] = 1.0
    coef, *_ = np.linalg.lstsq(x, np.r_[y, 0.0, 0.0], rcond=None)
    return Effects(mu=float(coef[0]),
                   segment={str(s): float(c) for s, c in zip(segs, coef[1:1 + ns])},
                   vehicle={str(v): float(c) for v, c in zip(vehs, coef[1 + ns:])})


@dataclass(frozen=True, kw_only=True)
class SegmentTrend:
    """The trend of one segment over the fleet's days.

    Level, latest value, Theil-Sen slope, rise, Mann-Kendall p-value and whether it is flagged
    as degrading.
    """

    segment: str
    chainage_m: float
    n: int
    level: float                  # exp(mu + s): the segment's ratio, vehicles removed
    latest: float                 # the mean adjusted ratio of the last day with data
    slope_pct_per_day: float      # Theil-Sen, in % of W_z per day
    rise_pct: float               # over the observed span
    p_value: float                # Mann-Kendall, one-sided (rising)
    flagged: bool


def segment_trends(tr: Traverses, eff: Effects, *, alpha: float = 0.05,
                   min_rise: float = 0.02) -> list[SegmentTrend]:
    """Each segment's trend and flag (module docstring), ranked for maintenance."""
    segs = sorted(set(tr.segment.tolist()))
    bound = alpha / max(len(segs), 1)
    out = []
    for s in segs:
        m = tr.segment == s
        order = np.argsort(tr.t_ns[m], kind='stable')
        t = tr.t_ns[m][order] / DAY_NS
        y = (np.log(tr.ratio[m]) - np.array([eff.vehicle[v] for v in tr.vehicle[m]]))[order]
        day = np.floor(t)
        latest = float(np.exp(y[day == day.max()].mean()))
        slope, p, rise = 0.0, 1.0, 0.0
        if np.unique(t).size >= 3 and t.max() > t.min():
            slope = float(stats.theilslopes(y, t)[0])
            tau = stats.kendalltau(t, y)
            if tau.statistic is not None and not math.isnan(tau.statistic):
                p = float(tau.pvalue / 2 if tau.statistic > 0 else 1 - tau.pvalue / 2)
            rise = math.exp(slope * (t.max() - t.min())) - 1
        out.append(SegmentTrend(
            segment=s, chainage_m=float(tr.chainage_m[m].mean()), n=int(m.sum()),
            level=math.exp(eff.mu + eff.segment[s]), latest=latest,
            slope_pct_per_day=100 * (math.exp(slope) - 1), rise_pct=100 * rise, p_value=p,
            flagged=p < bound and slope > 0 and rise >= min_rise))
    return sorted(out, key=lambda x: (not x.flagged, -x.latest))
