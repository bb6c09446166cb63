"""The calibrated catalog entries: a vehicle (and, with track fields, a track and a line).

They are written as site catalogs into a folder: ``DIR/vehicles.yaml`` is the catalog in use
(``DIR``'s own, if it has one, else the shipped one) plus the new entry, and likewise
``tracks.yaml`` and ``lines.yaml`` when a track field was fitted (the line is the measured line
with the fitted track on the segments that had the original one). With
``TRC_MONITOR_CONFIG=DIR`` (docs/catalogs.md) every command and node loads them like any other
entry; the files it does not hold come from the shipped ``config/``. The shipped catalog is
never changed. Every entry's ``sources`` carry the provenance: the tool and model versions, the
date, the recordings, the fitted values with their ranges and the misfit.
"""
from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml

from trc_monitor.app.calibration.run import CALIBRATION_VERSION, Calibration
from trc_monitor.base.errors import InputError
from trc_monitor.base.resources import config_path, load_yaml
from trc_monitor.catalog.fields import catalog_root
from trc_monitor.catalog.vehicles import Vehicle
from trc_monitor.simulation.model import MODEL_VERSION

MARK = 'calibrated by trc calibrate'


def _base(out: Path, name: str) -> Path:
    own = out / name
    return own if own.is_file() else config_path(name)


def _check_name(entries: Any, name: str, kind: str, base: Path, out: Path) -> None:
    if name in entries:
        srcs = entries[name].get('sources') or []
        mine = base.parent == out and any(str(s).startswith(MARK) for s in srcs)
        if not mine:
            raise InputError(f'--name {name!r} is already a {kind} of {base}; choose a new name '
                             '(a calibrated entry never replaces a catalog entry)')


def check_names(out: Path, name: str, *, track: bool) -> None:
    """Refuse ``name`` before any work when it is an entry this tool did not write in ``out``."""
    kinds = [('vehicles.yaml', 'vehicles', 'vehicle')]
    if track:
        kinds += [('tracks.yaml', 'tracks', 'track'), ('lines.yaml', 'lines', 'line')]
    for fname, key, kind in kinds:
        base = _base(out, fname)
        extra = ('levels',) if key == 'tracks' else ()
        _check_name(catalog_root(base, key, extra=extra)[0], name, kind, base, out)


def provenance(cal: Calibration, *, date: str, recordings: list[str]) -> list[str]:
    """The ``sources`` lines of a calibrated entry."""
    pr = cal.problem
    n_fit = sum(m.use == 'fit' for m in pr.measurements)
    out = [f'{MARK} ({CALIBRATION_VERSION}) on {date}',
           f'interaction model {MODEL_VERSION}; line {pr.line.name}; {pr.seeds} seeds',
           'recordings: ' + ', '.join(recordings)]
    for p, v, (a, b), st in zip(pr.params, cal.values, cal.ranges, cal.pinned):
        out.append(f'fitted {p.name} = {v:.4g} (default {p.default:.4g}; equally good '
                   f'{a:.4g}-{b:.4g}, {st})')
    out.append(f'misfit chi2 over {n_fit} measurements: {cal.chi2_default:.3g} at the default, '
               f'{cal.chi2_fitted:.3g} fitted (confirmation run)')
    return out


def vehicle_entry(v: Vehicle, *, description: str, sources: list[str]) -> dict[str, Any]:
    """A ``vehicles.yaml`` entry holding every value of ``v`` (no estimate needed)."""
    return {'description': description, 'sources': sources,
            'carbody_mass_kg': v.carbody_mass_kg,
            'carbody_pitch_inertia_kg_m2': v.carbody_pitch_inertia_kg_m2,
            'bogie_mass_kg': v.bogie_mass_kg,
            'bogie_pitch_inertia_kg_m2': v.bogie_pitch_inertia_kg_m2,
            'wheelset_mass_kg': v.wheelset_mass_kg,
            'primary': {'stiffness_n_per_m': v.primary.stiffness_n_per_m,
                        'damping_n_s_per_m': v.primary.damping_n_s_per_m},
            'secondary': {'stiffness_n_per_m': v.secondary.stiffness_n_per_m,
                          'damping_n_s_per_m': v.secondary.damping_n_s_per_m},
            'bogie_half_spacing_m': v.bogie_half_spacing_m,
            'wheelbase_half_m': v.wheelbase_half_m, 'axle_load_kg': v.axle_load_kg}


def _dump(path: Path, data: dict[str, Any], header: str) -> None:
    text = header + yaml.safe_dump(data, sort_keys=False, allow_unicode=True, width=99)
    tmp = path.with_suffix('.tmp')
    tmp.write_text(text, encoding='utf-8')
    tmp.replace(path)


def write_entries(cal: Calibration, out: Path, *, name: str, date: str,
                  recordings: list[str]) -> list[Path]:
    """Write the calibrated entries named ``name`` into the site catalog folder ``out``.

    Returns
    -------
    list of Path
        The catalog files written.

    Raises
    ------
    InputError
        ``name`` is already an entry that this tool did not write there.
    """
    from trc_monitor.app.calibration.params import apply
    pr = cal.problem
    v, t = apply(pr.params, cal.values, vehicle=pr.vehicle, track=pr.track)
    src = provenance(cal, date=date, recordings=recordings)
    header = (f'# Site catalog written by trc calibrate on {date}: the catalog it started from '
              'plus calibrated entries.\n# Use with TRC_MONITOR_CONFIG=<this folder> '
              '(docs/catalogs.md).\n')
    files: list[tuple[Path, dict[str, Any]]] = []
    vbase = _base(out, 'vehicles.yaml')
    ventries, _ = catalog_root(vbase, 'vehicles')
    _check_name(ventries, name, 'vehicle', vbase, out)
    vdata = copy.deepcopy(load_yaml(vbase))
    vdata['vehicles'][name] = vehicle_entry(
        replace_name(v, name), description=f'{v.description} - calibrated on {pr.line.name}',
        sources=src + [f'calibrated from vehicle {pr.vehicle.name}'])
    files.append((out / 'vehicles.yaml', vdata))
    if t is not None and any(p.kind == 'track' for p in pr.params):
        tbase = _base(out, 'tracks.yaml')
        tentries, _ = catalog_root(tbase, 'tracks', extra=('levels',))
        _check_name(tentries, name, 'track', tbase, out)
        tdata = copy.deepcopy(load_yaml(tbase))
        entry = copy.deepcopy(tdata['tracks'][t.name])
        for key in ('rail_pad_level', 'resilient_layer_level', 'subgrade_level'):
            entry.pop(key, None)
        entry.update(description=f'{t.description} - calibrated on {pr.line.name}',
                     sources=src + [f'calibrated from track {t.name}'],
                     rail_pad_stiffness_n_per_m=t.rail_pad_stiffness_n_per_m,
                     resilient_layer_stiffness_n_per_m2=t.resilient_layer_stiffness_n_per_m2,
                     subgrade_stiffness_n_per_m2=t.subgrade_stiffness_n_per_m2)
        if t.structure is not None and 'structure' in entry:
            entry['structure']['resilient_layer']['stiffness_n_per_m2'] = (
                t.structure.resilient_layer.stiffness_n_per_m2)
            entry['structure']['subgrade']['stiffness_n_per_m2'] = (
                t.structure.subgrade.stiffness_n_per_m2)
        tdata['tracks'][name] = entry
        files.append((out / 'tracks.yaml', tdata))
        lbase = _base(out, 'lines.yaml')
        lentries, _ = catalog_root(lbase, 'lines')
        _check_name(lentries, name, 'line', lbase, out)
        ldata = copy.deepcopy(load_yaml(lbase))
        for other in ldata['lines'].values():       # the copy lives elsewhere: absolute paths
            for seg in other.get('segments') or []:
                if seg.get('profile'):
                    seg['profile'] = str((lbase.parent / seg['profile']).resolve())
        line = copy.deepcopy(ldata['lines'][pr.line.name])
        for seg in line['segments']:
            if seg.get('track') == t.name:
                seg['track'] = name
        line['description'] = f'{line.get("description", pr.line.name)} - with track {name}'
        line['sources'] = list(line.get('sources') or []) + src
        ldata['lines'][name] = line
        files.append((out / 'lines.yaml', ldata))
    try:
        out.mkdir(parents=True, exist_ok=True)
        for path, data in files:
            _dump(path, data, header)
    except OSError as err:
        raise InputError(f'--catalog-out {str(out)!r}: cannot write: {err}') from err
    return [p for p, _ in files]


def replace_name(v: Vehicle, name: str) -> Vehicle:
    """``v`` renamed."""
    from dataclasses import replace
    return replace(v, name=name)
