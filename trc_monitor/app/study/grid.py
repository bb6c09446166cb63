"""A parametric study grid (``config/studies/*.yaml``) and the cases it expands to.

A grid names a vehicle, a base track structure (a ``tracks.yaml`` entry with ``structure``:
its beams and damping), and the axes that vary:

- ``tracks``: either an explicit list of ``{label, rail_pad, resilient_layer, subgrade}``, or
  the product of ``rail_pads``, ``resilient_layers`` and ``subgrades`` (paper §4.1, Tables 3-4).
  Each value is a Table 3 level name of ``tracks.yaml`` (``soft``, ``pu_hard`` ...) or a number
  in the catalog's units (N/m for pads, N/m^2 per rail for layers and subgrades, see
  docs/catalogs.md);
- ``severities`` (low, medium, high), ``speeds_kmh``, ``seeds``;
- ``damping`` (§4.2): damping ratios of the primary and of the secondary suspension, each
  varied with the other at the vehicle's own value (Figures 15-18). Absent: the vehicle's own.

Every case is keyed by its inputs, the interaction model's version and the simulation
settings, so a changed model or setting never reuses an old result.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from trc_monitor.base.errors import CatalogError, InputError
from trc_monitor.base.limits import STUDY_MAX_CASES
from trc_monitor.base.resources import load_yaml
from trc_monitor.base.severity import SEVERITIES
from trc_monitor.base.units import kmh_to_mps
from trc_monitor.base.validate import safe_name
from trc_monitor.catalog.fields import Fields
from trc_monitor.catalog.tracks import get_track, load_tracks
from trc_monitor.catalog.vehicles import get_vehicle
from trc_monitor.comfort.sperling import MIN_WINDOW_S

SCHEMA = 'trc_monitor/app/study/1'
_KEYS = ('schema', 'name', 'description', 'sources', 'vehicle', 'structure_track', 'length_m',
         'seeds', 'speeds_kmh', 'severities', 'tracks', 'rail_pads', 'resilient_layers',
         'subgrades', 'damping')
_KINDS = {'rail_pad': 'rail_pad_n_per_m', 'resilient_layer': 'resilient_layer_n_per_m2',
          'subgrade': 'subgrade_n_per_m2'}


@dataclass(frozen=True, kw_only=True)
class TrackCell:
    """One track of a study grid: three stiffnesses and the Table 3 levels they came from."""

    label: str
    rail_pad_n_per_m: float
    resilient_layer_n_per_m2: float
    subgrade_n_per_m2: float
    levels: tuple[str, str, str]           # the level names (or '' for numbers)


@dataclass(frozen=True, kw_only=True)
class StudyCase:
    """One simulation: everything that decides its W_z."""

    study: str
    vehicle: str
    structure_track: str
    track: TrackCell
    severity: str
    speed_kmh: float
    seed: int
    length_m: float
    dr_primary: float | None         # None: the vehicle's own damping
    dr_secondary: float | None

    def key(self, model: str, settings: dict[str, float]) -> str:
        """A content key: the inputs, the model version and the simulation settings."""
        blob = json.dumps({'case': asdict(self), 'model': model,
                           'settings': dict(sorted(settings.items()))}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:24]


@dataclass(frozen=True, kw_only=True)
class StudyGrid:
    """A study grid file: the fixed vehicle and structure, and the axes that vary."""

    name: str
    description: str
    sources: tuple[str, ...]
    vehicle: str
    structure_track: str
    length_m: float
    seeds: int
    speeds_kmh: tuple[float, ...]
    severities: tuple[str, ...]
    tracks: tuple[TrackCell, ...]
    dr_primary: tuple[float, ...]
    dr_secondary: tuple[float, ...]

    @property
    def n_cases(self) -> int:
        """How many cases the grid expands to, counted without expanding it."""
        damping = len(self.dr_primary) + len(self.dr_secondary) or 1
        return (len(self.tracks) * len(self.severities) * damping * len(self.speeds_kmh)
                * self.seeds)

    def check_size(self) -> None:
        """Refuse a grid of more than :data:`~trc_monitor.base.limits.STUDY_MAX_CASES` cases."""
        if self.n_cases > STUDY_MAX_CASES:
            raise InputError(f'study {self.name!r}: {self.n_cases} cases is more than the limit '
                             f'of {STUDY_MAX_CASES}')

    def iter_cases(self) -> Iterator[StudyCase]:
        """Every case, lazily, in a stable order: track, severity, damping, speed, seed."""
        damping: list[tuple[float | None, float | None]] = [(None, None)]
        if self.dr_primary or self.dr_secondary:
            damping = ([(p, None) for p in self.dr_primary]
                       + [(None, s) for s in self.dr_secondary])
        for tr, sev, (dp, ds), v, k in itertools.product(
                self.tracks, self.severities, damping, self.speeds_kmh, range(self.seeds)):
            yield StudyCase(study=self.name, vehicle=self.vehicle,
                            structure_track=self.structure_track, track=tr, severity=sev,
                            speed_kmh=v, seed=k, length_m=self.length_m, dr_primary=dp,
                            dr_secondary=ds)

    def cases(self) -> list[StudyCase]:
        """Every case as a list (the size is checked first)."""
        self.check_size()
        return list(self.iter_cases())


def _level(f: Fields, key: str, kind: str, levels: Any) -> tuple[float, str]:
    raw = f.raw(key)
    if isinstance(raw, str):
        table = levels[_KINDS[kind]]
        if raw not in table:
            raise f.error(key, f'{raw!r} is not a {kind} level of tracks.yaml: '
                          + ', '.join(table))
        return float(table[raw]), raw
    return f.number(key), ''


def load_grid(path: str | Path) -> StudyGrid:
    """Read and validate a study grid; errors name the file and the key."""
    p = Path(path)
    data = load_yaml(p)
    f = Fields(data, path=p, where='study', allowed=_KEYS)
    if f.text('schema') != SCHEMA:
        raise f.error('schema', f'must be {SCHEMA!r}')
    levels = load_tracks().levels
    tracks = []
    if f.has('tracks'):
        if any(f.has(k) for k in ('rail_pads', 'resilient_layers', 'subgrades')):
            raise f.error('tracks', 'give either tracks or rail_pads/resilient_layers/subgrades')
        for i, entry in enumerate(f.raw('tracks')):
            g = Fields(entry, path=p, where=f'tracks[{i}]',
                       allowed=('label', 'rail_pad', 'resilient_layer', 'subgrade'))
            vals = [_level(g, k, k, levels) for k in ('rail_pad', 'resilient_layer', 'subgrade')]
            tracks.append(TrackCell(label=g.text('label'), rail_pad_n_per_m=vals[0][0],
                                    resilient_layer_n_per_m2=vals[1][0],
                                    subgrade_n_per_m2=vals[2][0],
                                    levels=(vals[0][1], vals[1][1], vals[2][1])))
    else:
        axes: list[list[tuple[float, str]]] = []
        for key, kind in (('rail_pads', 'rail_pad'), ('resilient_layers', 'resilient_layer'),
                          ('subgrades', 'subgrade')):
            items = f.raw(key)
            if not isinstance(items, list) or not items:
                raise f.error(key, 'must be a non-empty list of levels or numbers')
            axes.append([_level(Fields({'v': x}, path=p, where=key, allowed=('v',)), 'v', kind,
                                levels) for x in items])
        if math.prod(len(a) for a in axes) > STUDY_MAX_CASES:
            raise f.error('rail_pads', f'{math.prod(len(a) for a in axes)} track cells is more '
                          f'than the limit of {STUDY_MAX_CASES} cases')
        for (pad, pl), (lay, ll), (sub, sl) in itertools.product(*axes):
            label = '/'.join(name or f'{value:g}' for name, value in ((pl, pad), (ll, lay),
                                                                         (sl, sub)))
            tracks.append(TrackCell(label=label, rail_pad_n_per_m=pad,
                                    resilient_layer_n_per_m2=lay, subgrade_n_per_m2=sub,
                                    levels=(pl, ll, sl)))
    sev = tuple(f.texts('severities'))
    for s in sev:
        if s not in SEVERITIES:
            raise f.error('severities', f'{s!r} is not one of {", ".join(SEVERITIES)}')
    speeds = tuple(float(v) for v in f.raw('speeds_kmh'))
    if not speeds or any(not 0 < v <= 400 for v in speeds):
        raise f.error('speeds_kmh', f'{speeds!r} must be speeds in (0, 400] km/h')
    seeds = f.raw('seeds')
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise f.error('seeds', f'{seeds!r} must be an integer >= 1')
    dp: tuple[float, ...] = ()
    ds: tuple[float, ...] = ()
    if f.has('damping'):
        g = Fields(f.raw('damping'), path=p, where='damping',
                   allowed=('primary_dr', 'secondary_dr'))
        dp = tuple(float(x) for x in g.raw('primary_dr'))
        ds = tuple(float(x) for x in g.raw('secondary_dr'))
        if any(x < 0 for x in dp + ds):
            raise g.error('primary_dr', 'damping ratios must be >= 0')
    length = f.number('length_m')
    fastest = max(speeds)
    if length / kmh_to_mps(fastest) < MIN_WINDOW_S:
        raise f.error('length_m', f'{length!r} m lasts {length / kmh_to_mps(fastest):.2f} s at '
                      f'{fastest:g} km/h; W_z needs >= {MIN_WINDOW_S:g} s')
    if not tracks:
        raise CatalogError(f'{p}: the grid has no tracks')
    base = get_track(f.text('structure_track'))        # both fail here, before any work
    if base.structure is None:
        raise f.error('structure_track', f'{base.name!r} has no structure in tracks.yaml')
    get_vehicle(f.text('vehicle'))
    grid = StudyGrid(name=safe_name(f'{p}: name', f.text('name')),
                     description=f.text('description'),
                     sources=tuple(f.texts('sources')), vehicle=f.text('vehicle'),
                     structure_track=f.text('structure_track'), length_m=length, seeds=seeds,
                     speeds_kmh=speeds, severities=sev, tracks=tuple(tracks), dr_primary=dp,
                     dr_secondary=ds)
    grid.check_size()
    return grid
