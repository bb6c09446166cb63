"""The track catalog (``config/tracks.yaml``): slab track systems and the paper's stiffness levels.

Units, one per quantity, whatever the paper's table wrote (docs/catalogs.md has each conversion):

* rail pad stiffness in N/m **per rail seat** (Table 1's 15e7 N/m, Table 3's 15/150/500 MN/m);
* resilient layer and subgrade stiffness in N/m **per metre of track under one rail**, i.e. N/m^2
  (Table 6's 14.5 MN/m for Isfahan is Table 1's Sylomer layer, E_dyn / t = 2.8e5 / 0.025 N/m^3,
  times half the slab width, 1.3 m: 14.56 MN/m per m);
* the prediction model (eq. 16) takes both in MN/m: :attr:`TrackSystem.rail_pad_mn_per_m` and
  :attr:`TrackSystem.resilient_layer_mn_per_m` divide by 1e6.

A track may name a Table 3 level (``rail_pad_level: soft``) instead of a number. The optional
``structure`` holds the beam and layer data the full interaction model needs (Table 1).
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from trc_monitor.base.errors import CatalogError
from trc_monitor.base.resources import config_path
from trc_monitor.catalog.fields import Fields, catalog_root

LEVEL_KINDS = ('rail_pad_n_per_m', 'resilient_layer_n_per_m2', 'subgrade_n_per_m2')


@dataclass(frozen=True, kw_only=True)
class Beam:
    """A layer modelled as an Euler-Bernoulli beam (per rail: half of a slab or base)."""

    flexural_rigidity_n_m2: float
    mass_kg_per_m: float


@dataclass(frozen=True, kw_only=True)
class Support:
    """A spring-dashpot layer, per metre of track under one rail."""

    stiffness_n_per_m2: float
    damping_n_s_per_m2: float


@dataclass(frozen=True, kw_only=True)
class TrackStructure:
    """The full model's track (paper §2, Table 1): three beams joined by springs and dashpots."""

    rail: Beam
    fastening_spacing_m: float
    rail_pad_damping_n_s_per_m: float
    slab: Beam
    resilient_layer: Support
    base: Beam
    subgrade: Support


@dataclass(frozen=True, kw_only=True)
class TrackSystem:
    """A slab track system as the prediction model (and optionally the full model) sees it."""

    name: str
    description: str
    sources: tuple[str, ...]
    rail_pad_stiffness_n_per_m: float
    resilient_layer_stiffness_n_per_m2: float
    subgrade_stiffness_n_per_m2: float | None
    structure: TrackStructure | None

    @property
    def rail_pad_mn_per_m(self) -> float:
        """The rail pad stiffness in the prediction model's unit, MN/m."""
        return self.rail_pad_stiffness_n_per_m / 1e6

    @property
    def resilient_layer_mn_per_m(self) -> float:
        """The resilient layer stiffness in MN/m, the prediction model's unit (N/m^2 / 1e6)."""
        return self.resilient_layer_stiffness_n_per_m2 / 1e6


@dataclass(frozen=True, kw_only=True)
class TrackCatalog:
    """The track catalog: track systems by name and the stiffness levels of Table 3."""

    tracks: Mapping[str, TrackSystem]
    levels: Mapping[str, Mapping[str, float]]   # Table 3, by LEVEL_KINDS


_TRACK_KEYS = ('description', 'sources', 'rail_pad_stiffness_n_per_m', 'rail_pad_level',
               'resilient_layer_stiffness_n_per_m2', 'resilient_layer_level',
               'subgrade_stiffness_n_per_m2', 'subgrade_level', 'structure')


def _levels(data: Any, path: Path) -> dict[str, dict[str, float]]:
    f = Fields(data, path=path, where='levels', allowed=LEVEL_KINDS)
    out = {}
    for kind in LEVEL_KINDS:
        g = Fields(f.mapping(kind), path=path, where=f'levels.{kind}',
                   allowed=list(f.mapping(kind)))
        out[kind] = {str(k): g.number(str(k)) for k in g.data}
    return out


def _value(f: Fields, key: str, level_key: str, kind: str,
           levels: Mapping[str, Mapping[str, float]], required: bool = True) -> float | None:
    if f.has(key) and f.has(level_key):
        raise f.error(level_key, f'give either {key} or {level_key}, not both')
    if f.has(level_key):
        level = f.text(level_key)
        if level not in levels[kind]:
            raise f.error(level_key, f'{level!r} is not a level of {kind}; known: '
                          + ', '.join(levels[kind]))
        return levels[kind][level]
    if f.has(key) or required:
        return f.number(key)
    return None


def _beam(data: Any, path: Path, where: str) -> Beam:
    f = Fields(data, path=path, where=where, allowed=('flexural_rigidity_n_m2', 'mass_kg_per_m'))
    return Beam(flexural_rigidity_n_m2=f.number('flexural_rigidity_n_m2'),
                mass_kg_per_m=f.number('mass_kg_per_m'))


def _support(data: Any, path: Path, where: str) -> Support:
    f = Fields(data, path=path, where=where,
               allowed=('stiffness_n_per_m2', 'damping_n_s_per_m2'))
    return Support(stiffness_n_per_m2=f.number('stiffness_n_per_m2'),
                   damping_n_s_per_m2=f.number('damping_n_s_per_m2', strict=False))


def _structure(data: Any, path: Path, where: str) -> TrackStructure:
    keys = ('rail', 'fastening_spacing_m', 'rail_pad_damping_n_s_per_m', 'slab',
            'resilient_layer', 'base', 'subgrade')
    f = Fields(data, path=path, where=where, allowed=keys)
    return TrackStructure(
        rail=_beam(f.raw('rail'), path, where + '.rail'),
        fastening_spacing_m=f.number('fastening_spacing_m'),
        rail_pad_damping_n_s_per_m=f.number('rail_pad_damping_n_s_per_m', strict=False),
        slab=_beam(f.raw('slab'), path, where + '.slab'),
        resilient_layer=_support(f.raw('resilient_layer'), path, where + '.resilient_layer'),
        base=_beam(f.raw('base'), path, where + '.base'),
        subgrade=_support(f.raw('subgrade'), path, where + '.subgrade'))


def load_tracks(path: Path | None = None) -> TrackCatalog:
    """Read and validate the track catalog; the shipped one by default."""
    p = path if path is not None else config_path('tracks.yaml')
    entries, top = catalog_root(p, 'tracks', extra=('levels',))
    levels = _levels(top.raw('levels'), p)
    tracks = {}
    for name, entry in entries.items():
        where = f'tracks.{name}'
        f = Fields(entry, path=p, where=where, allowed=_TRACK_KEYS)
        pad = _value(f, 'rail_pad_stiffness_n_per_m', 'rail_pad_level', 'rail_pad_n_per_m', levels)
        layer = _value(f, 'resilient_layer_stiffness_n_per_m2', 'resilient_layer_level',
                       'resilient_layer_n_per_m2', levels)
        assert pad is not None and layer is not None
        tracks[str(name)] = TrackSystem(
            name=str(name), description=f.text('description'), sources=f.texts('sources'),
            rail_pad_stiffness_n_per_m=pad, resilient_layer_stiffness_n_per_m2=layer,
            subgrade_stiffness_n_per_m2=_value(f, 'subgrade_stiffness_n_per_m2',
                                               'subgrade_level', 'subgrade_n_per_m2', levels,
                                               required=False),
            structure=(_structure(f.raw('structure'), p, where + '.structure')
                       if f.has('structure') else None))
    return TrackCatalog(tracks=tracks, levels=levels)


def get_track(name: str, path: Path | None = None) -> TrackSystem:
    """One track system by name; the error lists the names there are."""
    tracks = load_tracks(path).tracks
    if name not in tracks:
        raise CatalogError(f'track {name!r} is not in the catalog; known: '
                           + ', '.join(sorted(tracks)))
    return tracks[name]
