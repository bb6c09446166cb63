"""Measured per-segment W_z to calibrate against: a small table (YAML or CSV) or a recorded bag.

A table names its line and lists ``segment``, ``speed_kmh``, ``wz`` and optionally ``wz_sd`` (the
measurement's own standard uncertainty, default 0) and ``use`` (``fit``, the default, or
``holdout``: simulated and reported, never fitted). YAML::

    schema: trc_monitor/measurements/1
    line: tehran_line1
    source: Sadeghi et al., Table 7
    measurements:
      - {segment: S11, speed_kmh: 30, wz: 1.44}

CSV: a header ``line,segment,speed_kmh,wz[,wz_sd][,use]``; lines starting with ``#`` are
comments. A bag goes through the monitor core of ``trc replay`` (its line from the bag's
metadata); each complete, valid traverse is one measurement at its mean speed, rounded to
1 km/h so repeated runs share their simulations.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from trc_monitor.base.errors import CatalogError, InputError
from trc_monitor.base.resources import load_yaml
from trc_monitor.base.units import kmh_to_mps
from trc_monitor.catalog.fields import Fields
from trc_monitor.catalog.lines import Line
from trc_monitor.comfort.sperling import MIN_WINDOW_S

SCHEMA = 'trc_monitor/measurements/1'
USES = ('fit', 'holdout')
_ROW_KEYS = ('segment', 'speed_kmh', 'wz', 'wz_sd', 'use')
#: The largest W_z a measurement may have: Sperling's scale ends at 5 (paper §2.3, eq. 7).
MAX_WZ = 6.0


@dataclass(frozen=True, kw_only=True)
class Measurement:
    """One measured W_z of one segment at one speed."""

    source: str             # the file (and row) it came from
    line: str
    segment_id: str
    speed_kmh: float
    wz: float
    wz_sd: float = 0.0      # the measurement's own standard uncertainty
    use: str = 'fit'


def _row(data: Any, *, path: Path, where: str, line: str) -> Measurement:
    f = Fields(data, path=path, where=where, allowed=_ROW_KEYS)
    seg = f.raw('segment')
    wz = f.number('wz')
    if wz > MAX_WZ:
        raise f.error('wz', f'{wz!r} is above {MAX_WZ:g}, not a Sperling index')
    use = f.text('use', default='fit')
    if use not in USES:
        raise f.error('use', f'{use!r} must be one of {", ".join(USES)}')
    return Measurement(source=f'{path}: {where}', line=line, segment_id=str(seg),
                       speed_kmh=f.number('speed_kmh'), wz=wz,
                       wz_sd=f.optional_number('wz_sd', strict=False) or 0.0, use=use)


def read_table(path: Path) -> list[Measurement]:
    """The measurements of a YAML (``.yaml``/``.yml``) or CSV table; errors name file and row."""
    if path.suffix.lower() in ('.yaml', '.yml'):
        root = Fields(load_yaml(path), path=path, where='(top)',
                      allowed=('schema', 'line', 'source', 'measurements'))
        if root.text('schema') != SCHEMA:
            raise root.error('schema', f'{root.raw("schema")!r} is not {SCHEMA}')
        line = root.text('line')
        return [_row(r, path=path, where=f'measurements[{i}]', line=line)
                for i, r in enumerate(root.sequence('measurements'))]
    if path.suffix.lower() != '.csv':
        raise InputError(f'{str(path)!r}: a measurement table is .yaml, .yml or .csv, and a bag '
                         'is a folder or a .mcap / .db3 file')
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as err:
        raise InputError(f'{path}: cannot read: {err}') from err
    rows = list(csv.DictReader(r for r in text.splitlines() if r.strip()
                               and not r.lstrip().startswith('#')))
    if not rows:
        raise CatalogError(f'{path}: no measurement rows')
    out = []
    for i, r in enumerate(rows, start=1):
        line = (r.pop('line', None) or '').strip()
        if not line:
            raise CatalogError(f'{path}: row {i}: the line column is missing or empty')
        vals: dict[str, Any] = {}
        for k, v in r.items():
            if k is None or v is None or v.strip() == '':
                continue
            try:
                vals[k] = float(v) if k in ('speed_kmh', 'wz', 'wz_sd') else v.strip()
            except ValueError as err:
                raise CatalogError(f'{path}: row {i}: {k}={v!r} is not a number') from err
        out.append(_row(vals, path=path, where=f'row {i}', line=line))
    return out


def read_bag(path: Path, *, line: str | None = None) -> list[Measurement]:
    """The complete, valid segment traverses of a recorded bag, replayed as ``trc replay``
    does (the monitor's settings from the bag's metadata; ``line`` overrides the bag's)."""
    from trc_monitor.app.replay import replay_bag
    res = replay_bag(str(path), defaults=None if line is None else {'line': line}).result
    out = []
    for rec in res.segments:
        t = rec.traverse
        if not (t.complete and t.valid and t.wz is not None and rec.speed is not None):
            continue
        out.append(Measurement(source=f'{path}: {t.segment_id} at {t.t_start_ns} ns',
                               line=res.line, segment_id=t.segment_id,
                               speed_kmh=float(round(rec.speed[0] * 3.6)), wz=float(t.wz)))
    if not out:
        raise InputError(f'{path}: no complete, valid segment traverse to calibrate against')
    return out


def read_recordings(paths: list[str]) -> list[Measurement]:
    """Every measurement of the given tables and bags, in order."""
    out: list[Measurement] = []
    for text in paths:
        p = Path(text)
        if not p.exists():
            raise InputError(f'recording {text!r} does not exist')
        if p.is_dir() or p.suffix.lower() in ('.mcap', '.db3'):
            out += read_bag(p)
        else:
            out += read_table(p)
    return out


def check_against_line(ms: list[Measurement], line: Line) -> None:
    """Refuse, before any simulation, a measurement the line cannot reproduce.

    Raises
    ------
    InputError
        A recording of another line; a segment the line does not have; a speed at which the
        segment is not run (above its speed limit) or too short for W_z (under
        ``MIN_WINDOW_S``); no measurement to fit.
    """
    segs = {s.segment_id: s for s in line.segments}
    for m in ms:
        if m.line != line.name:
            raise InputError(f'{m.source}: a recording of line {m.line!r}, not of --line '
                             f'{line.name!r}')
        seg = segs.get(m.segment_id)
        if seg is None:
            raise InputError(f'{m.source}: segment {m.segment_id!r} is not a segment of '
                             f'{line.name}; known: ' + ', '.join(segs))
        if not (math.isfinite(m.speed_kmh) and m.speed_kmh > 0):
            raise InputError(f'{m.source}: speed_kmh={m.speed_kmh!r} must be > 0')
        if seg.speed_limit_kmh is not None and m.speed_kmh > seg.speed_limit_kmh:
            raise InputError(f'{m.source}: {m.speed_kmh:g} km/h is above the speed limit of '
                             f'segment {seg.segment_id} ({seg.speed_limit_kmh:g} km/h)')
        dur = (seg.end_m - seg.start_m) / kmh_to_mps(m.speed_kmh)
        if dur < MIN_WINDOW_S:
            raise InputError(f'{m.source}: segment {seg.segment_id} '
                             f'({seg.end_m - seg.start_m:g} m) at {m.speed_kmh:g} km/h lasts '
                             f'{dur:.2f} s; W_z needs >= {MIN_WINDOW_S:g} s')
    if not any(m.use == 'fit' for m in ms):
        raise InputError('no measurement to fit: every one is marked use: holdout')
