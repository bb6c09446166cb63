"""``trc catalog [vehicles|tracks|lines]``: what the shipped catalogs hold."""
from __future__ import annotations

import argparse
import json
from typing import Any

from trc_monitor.catalog.lines import load_lines
from trc_monitor.catalog.tracks import load_tracks
from trc_monitor.catalog.vehicles import load_vehicles

KINDS = ('vehicles', 'tracks', 'lines')


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``trc catalog`` to the ``trc`` sub-command parsers ``sub``."""
    p = sub.add_parser('catalog', help='list the vehicles, track systems and lines',
                       description=__doc__)
    p.add_argument('kind', nargs='?', choices=KINDS, default=None,
                   help='one catalog (default: all three)')
    p.add_argument('--json', action='store_true', help='print JSON instead of a table')


def _vehicles() -> list[dict[str, Any]]:
    out = []
    for v in load_vehicles().values():
        drs = v.damping_ratios()
        out.append({'name': v.name, 'description': v.description,
                    'carbody_mass_kg': v.carbody_mass_kg, 'bogie_mass_kg': v.bogie_mass_kg,
                    'primary_stiffness_n_per_m': v.primary.stiffness_n_per_m,
                    'secondary_stiffness_n_per_m': v.secondary.stiffness_n_per_m,
                    'dr_primary': None if drs is None else drs[0],
                    'dr_secondary': None if drs is None else drs[1],
                    'sources': list(v.sources)})
    return out


def _tracks() -> list[dict[str, Any]]:
    return [{'name': t.name, 'description': t.description,
             'rail_pad_mn_per_m': t.rail_pad_mn_per_m,
             'resilient_layer_mn_per_m': t.resilient_layer_mn_per_m,
             'subgrade_mn_per_m': (None if t.subgrade_stiffness_n_per_m2 is None
                                   else t.subgrade_stiffness_n_per_m2 / 1e6),
             'full_model_ready': t.structure is not None, 'sources': list(t.sources)}
            for t in load_tracks().tracks.values()]


def _lines() -> list[dict[str, Any]]:
    return [{'name': ln.name, 'description': ln.description, 'segments': len(ln.segments),
             'chainage_start_m': ln.start_m, 'chainage_end_m': ln.end_m,
             'tracks': sorted({s.track.name for s in ln.segments}),
             'sources': list(ln.sources)} for ln in load_lines().values()]


def _table(kind: str, rows: list[dict[str, Any]]) -> str:
    lines = [f'{kind}:']
    for r in rows:
        if kind == 'vehicles':
            dr = ('damping unknown (VC = 1)' if r['dr_primary'] is None
                  else f'DR_P {r["dr_primary"]:.2f}, DR_S {r["dr_secondary"]:.2f}')
            extra = f'carbody {r["carbody_mass_kg"]:g} kg, {dr}'
        elif kind == 'tracks':
            extra = (f'pad {r["rail_pad_mn_per_m"]:g} MN/m, layer '
                     f'{r["resilient_layer_mn_per_m"]:g} MN/m')
        else:
            extra = (f'{r["segments"]} segments, {r["chainage_start_m"]:g}-'
                     f'{r["chainage_end_m"]:g} m')
        lines.append(f'  {r["name"]:<18} {extra}')
    return '\n'.join(lines)


def run(args: argparse.Namespace) -> int:
    """Run ``trc catalog``; 0 on success (bad input raises TrcError: ``error: ...``, exit 2)."""
    readers = {'vehicles': _vehicles, 'tracks': _tracks, 'lines': _lines}
    kinds = [args.kind] if args.kind else list(KINDS)
    data = {k: readers[k]() for k in kinds}
    if args.json:
        print(json.dumps(data, indent=2))
    else:
        print('\n\n'.join(_table(k, rows) for k, rows in data.items()))
    return 0
