"""``trc fleet-baseline``: each segment's normal W_z, fitted from a fleet dataset's traverses.

**The form.** ``ln W_z = a_s + b_s (ln V - ln V_ref,s) + v_vehicle + e`` per segment ``s``
(:mod:`trc_monitor.prediction.baseline`). Why logs: W_z grows as a power of the speed in the
paper's regression (eq. 16's speed term is ``exp(b0 + b1 ln V)``), a vehicle multiplies W_z by a
factor (the two-way decomposition of :mod:`trc_monitor.app.fleet.trends` is additive in ln), and
run-to-run scatter is proportional to the level, so the residuals of ln W_z have one spread
over speeds and a deviation reads as a ratio.

**The vehicle effect** is the same two-way decomposition as ``trends.fit_effects`` (segment and
vehicle effects additive in ln, vehicle effects summing to zero), here with the segment's speed
line in place of its constant and solved by alternating weighted means, so a million rows need
no dense design matrix.

**Robust.** Huber's M-estimator by iteratively reweighted least squares: a residual beyond
``1.345 x scale`` gets weight ``1.345 x scale / |r|``; the scale of each segment is
``1.4826 x MAD`` of its residuals, recomputed at each step. A few bad runs therefore pull the
line by a bounded amount instead of in proportion to their size. The reported spread is the
final ``1.4826 x MAD`` (the standard deviation for normal residuals, and blind to outliers).

**Speed exponent.** When a segment's speeds span less than ``MIN_LN_SPEED_SPAN`` in ln (about
5 %), the slope is not identified: it is held at 0 (a level only) and the extrapolation flag
still marks speeds outside the narrow range seen.

Segments with fewer than ``min_traverses`` usable traverses, and with ``exclude_flagged`` the
segments the degradation rule flags, are not fitted: they are listed with the reason in the
file's ``fallback`` and answered by the next prediction source.
"""
from __future__ import annotations

from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from trc_monitor.app.fleet.pipeline import PIPELINE_VERSION
from trc_monitor.app.fleet.trends import (
    fit_effects,
    load_traverses,
    segment_trends,
    traverse_table,
)
from trc_monitor.base.errors import InputError, TrcError
from trc_monitor.catalog.lines import get_line
from trc_monitor.prediction.baseline import SCHEMA_VERSION, Baseline, SegmentBaseline
from trc_monitor.prediction.model import MODEL_VERSION

HUBER_K = 1.345
MAD_TO_SIGMA = 1.4826
MIN_LN_SPEED_SPAN = 0.05
#: smallest spread written (ln units): a perfectly repeated synthetic run has MAD 0
MIN_SPREAD = 1e-3
ITERATIONS = 12


@dataclass(frozen=True, kw_only=True)
class FitInput:
    """Usable traverses as arrays: segment and vehicle codes, ln V, ln W_z."""

    segments: np.ndarray          # the names, sorted
    vehicles: np.ndarray
    seg: np.ndarray               # int codes per traverse
    veh: np.ndarray
    ln_v: np.ndarray
    ln_wz: np.ndarray


def _group_median(codes: np.ndarray, values: np.ndarray, n_groups: int) -> np.ndarray:
    """The median of ``values`` within each code (NaN for an empty group); ``codes`` sorted."""
    bounds = np.searchsorted(codes, np.arange(n_groups + 1))
    return np.array([np.median(values[a:b]) if b > a else np.nan
                     for a, b in zip(bounds[:-1], bounds[1:])])


def fit_segments(x: FitInput, *, robust: bool = True, iterations: int = ITERATIONS
                 ) -> dict[str, Any]:
    """The robust two-way fit (module docstring) of every segment in ``x``.

    Returns arrays per segment (``ln_wz_ref``, ``speed_ref_mps``, ``speed_exponent``,
    ``spread``, ``n``, ``speed_min_mps``, ``speed_max_mps``) and ``vehicles``: id -> effect.
    """
    ns, nv = x.segments.size, x.vehicles.size
    order = np.argsort(x.seg, kind='stable')         # segments contiguous: medians by slice
    s, v, lv, y = x.seg[order], x.veh[order], x.ln_v[order], x.ln_wz[order]
    n = np.bincount(s, minlength=ns)
    ref = _group_median(s, lv, ns)
    dx = lv - ref[s]
    lo = np.full(ns, np.inf)
    hi = np.full(ns, -np.inf)
    np.minimum.at(lo, s, lv)
    np.maximum.at(hi, s, lv)
    fit_slope = (hi - lo) >= MIN_LN_SPEED_SPAN
    w = np.ones_like(y)
    veff = np.zeros(nv)
    a = np.zeros(ns)
    b = np.zeros(ns)
    for _ in range(iterations if robust else 1):
        for _inner in range(3):               # alternate: segment lines, vehicle effects
            yy = y - veff[v]
            sw = np.bincount(s, w, ns)
            sx = np.bincount(s, w * dx, ns)
            sy = np.bincount(s, w * yy, ns)
            sxx = np.bincount(s, w * dx * dx, ns)
            sxy = np.bincount(s, w * dx * yy, ns)
            det = sw * sxx - sx * sx
            with np.errstate(divide='ignore', invalid='ignore'):
                b = np.where(fit_slope & (det > 0), (sw * sxy - sx * sy) / det, 0.0)
                a = (sy - b * sx) / sw
            if nv > 1:
                r = y - a[s] - b[s] * dx
                vw = np.bincount(v, w, nv)
                veff = np.bincount(v, w * r, nv) / vw
                shift = veff.mean()              # effects sum to zero; the level absorbs it
                veff -= shift
                a = a + shift
        res = y - a[s] - b[s] * dx - veff[v]
        scale = MAD_TO_SIGMA * _group_median(s, np.abs(res), ns)
        if not robust:
            break
        c = HUBER_K * np.maximum(scale, MIN_SPREAD)[s]
        ar = np.abs(res)
        w = np.where(ar <= c, 1.0, c / np.maximum(ar, 1e-300))
    res = y - a[s] - b[s] * dx - veff[v]
    spread = np.maximum(MAD_TO_SIGMA * _group_median(s, np.abs(res), ns), MIN_SPREAD)
    return {'ln_wz_ref': a, 'speed_ref_mps': np.exp(ref), 'speed_exponent': b,
            'spread': spread, 'n': n, 'speed_min_mps': np.exp(lo), 'speed_max_mps': np.exp(hi),
            'vehicles': {str(k): float(e) for k, e in zip(x.vehicles, veff)}}


def _codes(col: Any) -> tuple[np.ndarray, np.ndarray]:
    """(sorted names, int code per row) of a string column, by pyarrow's dictionary encoding
    (a million strings are never compared in Python or sorted as objects)."""
    import pyarrow.compute as pc
    enc = pc.dictionary_encode(pc.fill_null(col, '')).combine_chunks()
    names = np.array(enc.dictionary.to_pylist(), dtype=str)
    order = np.argsort(names)
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    return names[order], rank[enc.indices.to_numpy(zero_copy_only=False)]


def _ns(day: str | None, name: str) -> int | None:
    if day is None:
        return None
    try:
        d = datetime.strptime(day, '%Y-%m-%d').replace(tzinfo=UTC)
    except ValueError as err:
        raise InputError(f'{name}={day!r} must be a date YYYY-MM-DD') from err
    return int(d.timestamp()) * 10**9


def _date(t_ns: int) -> str:
    return datetime.fromtimestamp(t_ns / 1e9, tz=UTC).strftime('%Y-%m-%d')


def fit_baseline(dataset: Path, *, line: str, since: str | None = None,
                 until: str | None = None, exclude_flagged: bool = False,
                 min_traverses: int = 20, robust: bool = True) -> Baseline:
    """Fit the baseline of ``line`` from the dataset (module docstring).

    ``since``/``until``: dates ``YYYY-MM-DD`` (UTC), inclusive, on a traverse's start.
    ``min_traverses``: fewer than this and a segment falls back to the next source.
    """
    import pyarrow.compute as pc
    if min_traverses < 3:
        raise InputError(f'{min_traverses=} must be >= 3')
    t0, t1 = _ns(since, 'since'), _ns(until, 'until')
    if t1 is not None:
        t1 += 86_400 * 10**9                 # the whole of the last day
    if t0 is not None and t1 is not None and t1 <= t0:
        raise InputError(f'until={until!r} must not be before since={since!r}')
    cols = ['bag', 'line', 'segment_id', 'vehicle_id', 't_start_ns', 'wz_measured',
            'speed_mean_mps', 'complete', 'valid', 'prediction_version']
    t = traverse_table(dataset, cols)
    keep = pc.and_(pc.and_(t['complete'], t['valid']), pc.equal(t['line'], line))
    keep = pc.and_(keep, pc.and_(pc.greater(pc.fill_null(t['wz_measured'], 0.0), 0.0),
                                 pc.greater(pc.fill_null(t['speed_mean_mps'], 0.0), 0.0)))
    if t0 is not None:
        keep = pc.and_(keep, pc.greater_equal(t['t_start_ns'], t0))
    if t1 is not None:
        keep = pc.and_(keep, pc.less(t['t_start_ns'], t1))
    t = t.filter(keep)
    if t.num_rows == 0:
        raise InputError(f'{dataset}: no complete, valid traverse of line {line!r}'
                         + (f' from {since}' if since else '') + (f' to {until}' if until else ''))
    seg_names, seg_code = _codes(t['segment_id'])
    fallback: dict[str, str] = {}
    use = np.ones(t.num_rows, dtype=bool)
    if exclude_flagged:
        tr = load_traverses(dataset, line=line)
        m = np.ones(tr.t_ns.size, dtype=bool)
        if t0 is not None:
            m &= tr.t_ns >= t0
        if t1 is not None:
            m &= tr.t_ns < t1
        if m.any():
            sub = type(tr)(**{k: getattr(tr, k)[m] for k in tr.__dataclass_fields__})
            for st in segment_trends(sub, fit_effects(sub)):
                if st.flagged:
                    fallback[st.segment] = (f'flagged by the degradation rule '
                                            f'({st.slope_pct_per_day:+.2f} %/day)')
                    use &= seg_code != int(np.searchsorted(seg_names, st.segment))
    counts = np.bincount(seg_code[use], minlength=seg_names.size)
    for k, (name, c) in enumerate(zip(seg_names, counts)):
        if str(name) not in fallback and c < min_traverses:
            fallback[str(name)] = f'{c} traverses, fewer than {min_traverses}'
            use &= seg_code != k
    try:
        known = [sg.segment_id for sg in get_line(line).segments]
    except TrcError:
        known = []                               # a line of another catalog: its ids only
    for sid in known:
        if sid not in seg_names:
            fallback[sid] = 'no complete, valid traverse'
    if not use.any():
        raise InputError(f'{dataset}: no segment of line {line!r} has {min_traverses} usable '
                         'traverses: ' + '; '.join(f'{k}: {v}' for k, v in fallback.items()))
    veh_names, veh_code = _codes(t['vehicle_id'])
    kept, s_code = np.unique(seg_code[use], return_inverse=True)
    usegs = seg_names[kept]
    vkept, v_code = np.unique(veh_code[use], return_inverse=True)
    x = FitInput(segments=usegs, vehicles=veh_names[vkept], seg=s_code, veh=v_code,
                 ln_v=np.log(t['speed_mean_mps'].to_numpy()[use]),
                 ln_wz=np.log(t['wz_measured'].to_numpy()[use]))
    f = fit_segments(x, robust=robust)
    out = {}
    for i, name in enumerate(usegs):
        out[str(name)] = SegmentBaseline(
            segment_id=str(name), ln_wz_ref=float(f['ln_wz_ref'][i]),
            speed_ref_mps=float(f['speed_ref_mps'][i]),
            speed_exponent=float(f['speed_exponent'][i]), spread=float(f['spread'][i]),
            n=int(f['n'][i]), speed_min_mps=float(f['speed_min_mps'][i]),
            speed_max_mps=float(f['speed_max_mps'][i]))
    ts = t['t_start_ns'].to_numpy()[use]
    bag_names, bag_code = _codes(t['bag'])
    pv_names, pv_code = _codes(t['prediction_version'])
    pv = sorted(str(p) for p in pv_names[np.unique(pv_code[use])])
    first, last = _date(int(ts.min())), _date(int(ts.max()))
    prov = {'dataset': str(dataset), 'first_date': first, 'last_date': last,
            'since': since, 'until': until, 'exclude_flagged': exclude_flagged,
            'min_traverses': min_traverses, 'n_bags': int(np.unique(bag_code[use]).size),
            'n_traverses': int(use.sum()), 'pipeline_version': PIPELINE_VERSION,
            'prediction_model_version': MODEL_VERSION,
            'dataset_prediction_versions': [str(p) for p in pv],
            'schema_version': SCHEMA_VERSION, 'fit': 'huber' if robust else 'least squares'}
    version = f'baseline {Path(dataset).name} {first}..{last}'
    return Baseline(line=line, version=version, segments=out, vehicles=f['vehicles'],
                    fallback=dict(sorted(fallback.items())), provenance=prov)

