"""``trc calibrate``: fit free vehicle/track parameters of the interaction model to measured W_z.

The recordings are measurement tables (YAML or CSV, docs/interaction-model.md) or bags (replayed
as ``trc replay`` does). Every input is checked before any simulation. The traverses run on the
Dask path of ``trc study`` (local cluster or ``--scheduler``), stored per case under ``--out``,
so an interrupted calibration resumes. The result is a calibrated catalog entry named ``--name``
in the site catalog folder ``--catalog-out``: use it with ``TRC_MONITOR_CONFIG=DIR``.
"""
from __future__ import annotations

import argparse
import datetime
import json
from pathlib import Path
from typing import Any

from trc_monitor.app.calibration.entry import check_names, write_entries
from trc_monitor.app.calibration.measurements import check_against_line, read_recordings
from trc_monitor.app.calibration.params import KNOWN, free_parameters, full_vehicle, parse_free
from trc_monitor.app.calibration.run import (
    Problem,
    calibrate,
    dask_mapper,
    measured_line,
    report,
    serial_mapper,
)
from trc_monitor.app.cluster import WORKER_WAIT_S, local_workers, worker_wait
from trc_monitor.base.errors import InputError
from trc_monitor.catalog.lines import get_line
from trc_monitor.catalog.vehicles import get_vehicle
from trc_monitor.cli.progress import Progress
from trc_monitor.simulation.model import load_sim_config

MAX_SEEDS = 50


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``trc calibrate`` to the ``trc`` sub-command parsers ``sub``."""
    p = sub.add_parser('calibrate', help='fit the interaction model to measured W_z (Dask)',
                       description=__doc__)
    p.add_argument('recordings', nargs='+', metavar='RECORDING',
                   help='measurement table (.yaml/.csv) or bag (folder, .mcap, .db3)')
    p.add_argument('--line', required=True, help='the line the recordings were made on')
    p.add_argument('--vehicle', required=True, help='the vehicle to calibrate')
    p.add_argument('--free', action='append', required=True, metavar='NAME=LO:HI',
                   help='a catalog field to fit, with bounds in its unit (repeat); known: '
                   + ', '.join(KNOWN))
    p.add_argument('--seeds', type=int, default=3, help='rails per segment x speed (3)')
    p.add_argument('--name', default=None,
                   help='name of the calibrated entry (default: VEHICLE_cal)')
    p.add_argument('--out', default=None, metavar='DIR',
                   help='results folder, resumable (default: calibrate_LINE_VEHICLE)')
    p.add_argument('--catalog-out', default=None, metavar='DIR',
                   help='site catalog folder for the entry (default: OUT/catalog)')
    p.add_argument('--scheduler', default=None, metavar='ADDRESS',
                   help='an existing Dask scheduler, e.g. tcp://10.0.0.5:8786')
    p.add_argument('--worker-wait', type=float, default=WORKER_WAIT_S, metavar='S',
                   help='with --scheduler: wait at most S seconds for a first worker '
                   f'({WORKER_WAIT_S:g})')
    p.add_argument('--workers', type=int, default=None,
                   help='local worker processes (default: the cores; 0: in this process)')
    p.add_argument('--json', action='store_true', help='print the report as JSON')


def run(args: argparse.Namespace) -> int:
    """Run ``trc calibrate``; 0 on success (bad input raises TrcError: ``error: ...``, exit 2)."""
    if not 2 <= args.seeds <= MAX_SEEDS:
        raise InputError(f'--seeds {args.seeds!r} must be 2..{MAX_SEEDS} (the seed spread '
                         'weighs the misfit)')
    local_workers(args.workers, minimum=0)        # 0: in this process, no cluster
    worker_wait(args.worker_wait)
    line, vehicle = get_line(args.line), get_vehicle(args.vehicle)
    conf = load_sim_config()
    ms = read_recordings(args.recordings)
    check_against_line(ms, line)
    segs = {m.segment_id for m in ms}
    tracks = {s.track.name: s.track for s in line.segments if s.segment_id in segs}
    track = next(iter(tracks.values())) if len(tracks) == 1 else None
    params = free_parameters([parse_free(t) for t in args.free], vehicle=vehicle, track=track,
                             conf=conf)
    has_track = any(p.kind == 'track' for p in params)
    name = args.name or f'{vehicle.name}_cal'
    out = Path(args.out or f'calibrate_{line.name}_{vehicle.name}')
    cat = Path(args.catalog_out) if args.catalog_out else out / 'catalog'
    check_names(cat, name, track=has_track)
    problem = Problem(line=measured_line(line, ms), vehicle=full_vehicle(vehicle, conf),
                      track=track if has_track else None, params=params,
                      measurements=tuple(ms), seeds=args.seeds, conf=conf)
    mapper = (serial_mapper if args.workers == 0
              else dask_mapper(args.scheduler, args.workers, worker_wait_s=args.worker_wait))
    bar = Progress('calibrate')
    try:
        cal = calibrate(problem, out, mapper=mapper, progress=bar)
    finally:
        bar.close()
    date = datetime.datetime.now(datetime.UTC).date().isoformat()
    files = write_entries(cal, cat, name=name, date=date,
                          recordings=[str(Path(r).resolve()) for r in args.recordings])
    rep: dict[str, Any] = dict(report(cal), name=name, date=date,
                               catalog_files=[str(f) for f in files],
                               use=f'TRC_MONITOR_CONFIG={cat}')
    (out / 'calibration.json').write_text(json.dumps(rep, indent=1) + '\n', encoding='utf-8')
    if args.json:
        print(json.dumps(rep, indent=1))
        return 0
    print(f'{line.name} / {vehicle.name}: {len(params)} free parameters, '
          f'{rep["fitted_measurements"]} fitted measurements, {args.seeds} seeds '
          f'({cal.traverses} traverses, {cal.traverses_run} run now)')
    if rep['underdetermined']:
        print('  more free parameters than measurements: the data cannot pin them all down')
    print(f'  {"parameter":<36} {"default":>10} {"fitted":>10}   equally good')
    for p in rep['parameters']:
        print(f'  {p["name"]:<36} {p["default"]:>10.4g} {p["fitted"]:>10.4g}   '
              f'{p["range"][0]:.4g}-{p["range"][1]:.4g} ({p["status"]})')
    print(f'  chi2: {cal.chi2_default:.3g} at the default, {cal.chi2_fitted:.3g} fitted')
    print(f'  {"segment":<8} {"km/h":>5} {"use":<7} {"measured":>8} {"default":>8} '
          f'{"fitted":>8} {"sigma":>6}')
    for r in rep['residuals']:
        print(f'  {r["segment_id"]:<8} {r["speed_kmh"]:>5g} {r["use"]:<7} '
              f'{r["measured_wz"]:>8.3f} {r["default_wz"]:>8.3f} {r["fitted_wz"]:>8.3f} '
              f'{r["sigma"]:>6.3f}')
    print(f'wrote {", ".join(str(f) for f in files)}; use: TRC_MONITOR_CONFIG={cat} '
          f'trc simulate --vehicle {name} ...')
    return 0
