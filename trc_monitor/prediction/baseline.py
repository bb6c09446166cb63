"""A line's own normal, learned from the fleet (``baseline.json`` of ``trc fleet-baseline``).

Each segment's W_z is a power of the speed, with a multiplicative vehicle factor::

    ln W_z = a_s + b_s (ln V - ln V_ref,s) + v_vehicle + e,      e ~ spread sigma_s

``a_s`` is the segment's level at its reference speed ``V_ref,s`` (the median speed seen),
``b_s`` its speed exponent, ``v_vehicle`` a vehicle's effect (zero for a vehicle the fleet did
not see: the fleet's average train), ``sigma_s`` the robust (MAD-based) spread of the residuals
in natural-log units, so a deviation of ``z`` spreads is a ratio of ``exp(z sigma_s)``. The fit
itself is :mod:`trc_monitor.app.fleet.baseline`; this module reads, validates and answers.

A speed outside ``[speed_min_mps, speed_max_mps]`` seen by the fit (widened by 1 %) is an
extrapolation and is flagged like the paper model's. Segments the fit left out (too few
traverses, flagged by the degradation rule) are listed in ``fallback`` with the reason; the
monitor answers them from the next source of its chain.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from trc_monitor.base.errors import CatalogError
from trc_monitor.base.resources import JSON_MAX_BYTES, read_bounded_text
from trc_monitor.prediction.table import PredictionTable, SpeedCurve

BASELINE_FORMAT = 'trc_monitor/baseline'
#: the schema this code writes and the newest it reads
SCHEMA_VERSION = 1
#: relative margin on the speed range seen before a speed counts as extrapolated
SPEED_MARGIN = 0.01


@dataclass(frozen=True, kw_only=True)
class SegmentBaseline:
    """One segment's normal (module docstring): level, speed exponent, spread, support."""

    segment_id: str
    ln_wz_ref: float              # a_s: ln W_z at the reference speed, fleet-average vehicle
    speed_ref_mps: float          # V_ref,s [m/s]
    speed_exponent: float         # b_s [1]
    spread: float                 # sigma_s of ln W_z [1], robust (1.4826 x MAD)
    n: int                        # traverses behind the fit
    speed_min_mps: float          # speed range seen [m/s]
    speed_max_mps: float

    def ln_wz(self, speed_mps: float, vehicle_effect: float = 0.0) -> float:
        """ln W_z at ``speed_mps`` (> 0) for a vehicle of effect ``vehicle_effect``."""
        return (self.ln_wz_ref + self.speed_exponent * math.log(speed_mps / self.speed_ref_mps)
                + vehicle_effect)

    def extrapolated(self, speed_mps: float) -> bool:
        """Whether ``speed_mps`` lies outside the speeds the fit saw (widened by
        ``SPEED_MARGIN`` either side: a traverse's mean speed is itself rounded)."""
        return not (self.speed_min_mps * (1 - SPEED_MARGIN) <= speed_mps
                    <= self.speed_max_mps * (1 + SPEED_MARGIN))


@dataclass(frozen=True, kw_only=True)
class Baseline:
    """A validated baseline of one line."""

    line: str
    version: str                                   # names the dataset and period
    segments: dict[str, SegmentBaseline]
    vehicles: dict[str, float]                     # vehicle id -> effect on ln W_z
    fallback: dict[str, str] = field(default_factory=dict)    # segment id -> why not fitted
    provenance: dict[str, Any] = field(default_factory=dict)

    def answer(self, segment_id: str, speed_mps: float, vehicle_id: str = ''
               ) -> tuple[float, float, bool] | None:
        """(W_z, spread of ln W_z, extrapolated) of the segment, or None (no answer here)."""
        seg = self.segments.get(segment_id)
        if seg is None or not speed_mps > 0:
            return None
        wz = math.exp(seg.ln_wz(speed_mps, self.vehicles.get(vehicle_id, 0.0)))
        return wz, seg.spread, seg.extrapolated(speed_mps)


def baseline_table(b: Baseline, *, vehicle_id: str = '', points: int = 9) -> PredictionTable:
    """The baseline as speed curves, for ``SegmentPrediction`` messages (``interaction_sim``).

    Each fitted segment gets ``points`` speeds spaced evenly in ln V over the speed range seen
    (widened by ``SPEED_MARGIN``; one speed when the range is a point), ``wz_mean`` the
    baseline there and ``wz_std = wz_mean (exp(spread) - 1)``, from which the monitor recovers
    ``spread = ln(1 + wz_std / wz_mean)``; ``seeds`` holds the count of traverses.
    """
    eff = b.vehicles.get(vehicle_id, 0.0)
    curves = {}
    for sid, seg in b.segments.items():
        lo, hi = seg.speed_min_mps * (1 - SPEED_MARGIN), seg.speed_max_mps * (1 + SPEED_MARGIN)
        n = points if hi > lo else 1
        speeds = [lo * (hi / lo) ** (k / max(n - 1, 1)) for k in range(n)]
        wz = [math.exp(seg.ln_wz(v, eff)) for v in speeds]
        curves[sid] = SpeedCurve(speed_mps=tuple(speeds), wz_mean=tuple(wz),
                                 wz_std=tuple(w * math.expm1(seg.spread) for w in wz),
                                 seeds=(seg.n,) * n)
    return PredictionTable(source='baseline', model_version=b.version, line=b.line,
                           vehicle=vehicle_id, curves=curves)


def baseline_to_dict(b: Baseline) -> dict[str, Any]:
    """The JSON document of a baseline (the inverse of :func:`baseline_from_dict`)."""
    return {'format': BASELINE_FORMAT, 'schema_version': SCHEMA_VERSION, 'line': b.line,
            'version': b.version, 'provenance': b.provenance,
            'model': 'ln W_z = ln_wz_ref + speed_exponent ln(V / speed_ref) + vehicle effect',
            'vehicles': b.vehicles,
            'segments': [{'segment_id': s.segment_id, 'ln_wz_ref': s.ln_wz_ref,
                          'speed_ref_mps': s.speed_ref_mps, 'speed_exponent': s.speed_exponent,
                          'spread': s.spread, 'n': s.n, 'speed_min_mps': s.speed_min_mps,
                          'speed_max_mps': s.speed_max_mps} for s in b.segments.values()],
            'fallback': b.fallback}


def _num(where: str, name: str, v: Any, *, low: float | None = None,
         positive: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise CatalogError(f'{where}: {name}={v!r} must be a finite number')
    if positive and not v > 0:
        raise CatalogError(f'{where}: {name}={v!r} must be > 0')
    if low is not None and v < low:
        raise CatalogError(f'{where}: {name}={v!r} must be >= {low:g}')
    return float(v)


def _segment(where: str, row: Any) -> SegmentBaseline:
    if not isinstance(row, dict) or not isinstance(row.get('segment_id'), str) \
            or not row['segment_id']:
        raise CatalogError(f'{where}: a segment entry without a segment_id: {row!r:.80}')
    w = f'{where}: segment {row["segment_id"]!r}'
    n = row.get('n')
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise CatalogError(f'{w}: n={n!r}: an empty segment (a fitted segment needs n >= 1 '
                           'traverses; list it under fallback instead)')
    lo = _num(w, 'speed_min_mps', row.get('speed_min_mps'), positive=True)
    hi = _num(w, 'speed_max_mps', row.get('speed_max_mps'), positive=True)
    if hi < lo:
        raise CatalogError(f'{w}: speed_max_mps={hi!r} must be >= speed_min_mps={lo!r}')
    return SegmentBaseline(
        segment_id=row['segment_id'], ln_wz_ref=_num(w, 'ln_wz_ref', row.get('ln_wz_ref')),
        speed_ref_mps=_num(w, 'speed_ref_mps', row.get('speed_ref_mps'), positive=True),
        speed_exponent=_num(w, 'speed_exponent', row.get('speed_exponent')),
        spread=_num(w, 'spread', row.get('spread'), positive=True), n=n,
        speed_min_mps=lo, speed_max_mps=hi)


def baseline_from_dict(doc: Any, *, where: str = 'baseline', line: str | None = None
                       ) -> Baseline:
    """Validate a baseline document; ``line``: the line it must be for.

    Raises
    ------
    CatalogError
        Naming what is wrong: another format or line, a newer schema, a NaN, zero or negative
        spread, an empty segment, a bad vehicle effect.
    """
    if not isinstance(doc, dict) or doc.get('format') != BASELINE_FORMAT:
        raise CatalogError(f'{where}: format must be {BASELINE_FORMAT!r} (a trc fleet-baseline '
                           'file)')
    ver = doc.get('schema_version')
    if isinstance(ver, bool) or not isinstance(ver, int) or ver < 1:
        raise CatalogError(f'{where}: schema_version={ver!r} must be an integer >= 1')
    if ver > SCHEMA_VERSION:
        raise CatalogError(f'{where}: schema_version={ver} is newer than this trc_monitor reads '
                           f'({SCHEMA_VERSION}): upgrade trc_monitor or refit the baseline')
    name = doc.get('line')
    if not isinstance(name, str) or not name:
        raise CatalogError(f'{where}: line={name!r} must name a line')
    if line is not None and name != line:
        raise CatalogError(f'{where}: the baseline is for line {name!r}, not {line!r}')
    rows = doc.get('segments')
    if not isinstance(rows, list):
        raise CatalogError(f'{where}: segments must be a list')
    segs: dict[str, SegmentBaseline] = {}
    for row in rows:
        s = _segment(where, row)
        if s.segment_id in segs:
            raise CatalogError(f'{where}: segment {s.segment_id!r} appears twice')
        segs[s.segment_id] = s
    veh = doc.get('vehicles', {})
    if not isinstance(veh, dict):
        raise CatalogError(f'{where}: vehicles must map vehicle ids to effects')
    vehicles = {str(k): _num(where, f'vehicles[{k!r}]', v) for k, v in veh.items()}
    fb = doc.get('fallback', {})
    if not isinstance(fb, dict):
        raise CatalogError(f'{where}: fallback must map segment ids to reasons')
    prov = doc.get('provenance', {})
    return Baseline(line=name, version=str(doc.get('version', '')), segments=segs,
                    vehicles=vehicles, fallback={str(k): str(v) for k, v in fb.items()},
                    provenance=prov if isinstance(prov, dict) else {})


def read_baseline(path: str | Path, *, line: str | None = None) -> Baseline:
    """Read and validate ``baseline.json``; every error is a :class:`CatalogError` naming it."""
    p = Path(path)
    try:
        doc = json.loads(read_bounded_text(p, JSON_MAX_BYTES))
    except OSError as err:
        raise CatalogError(f'{p}: cannot read the baseline: {err}') from err
    except ValueError as err:         # json.JSONDecodeError, or NaN spelled in the file
        raise CatalogError(f'{p}: not JSON: {err}') from err
    return baseline_from_dict(doc, where=str(p), line=line)
