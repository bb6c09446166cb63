"""``trc simulate``: the full interaction model over the segments of a line -> a prediction table.

Each segment x speed is simulated with ``--seeds`` random FRA profiles of the segment's severity;
the table holds the mean W_z and its spread. ``comfort_monitor`` reads the table with
``prediction_source: table``.
"""
from __future__ import annotations

import argparse
import json
import math
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from trc_monitor.app.simulate import simulate_table
from trc_monitor.app.synthetic import recording_from_run
from trc_monitor.base.errors import InputError
from trc_monitor.base.limits import MAX_SPEED_KMH, SIM_MAX_RUN_S, SIM_MAX_SEEDS
from trc_monitor.base.outputs import writable_dir, writable_file
from trc_monitor.catalog.lines import Line, get_line
from trc_monitor.catalog.vehicles import Vehicle, get_vehicle
from trc_monitor.cli.progress import Progress
from trc_monitor.simulation.model import (
    MODEL_VERSION,
    SegmentRun,
    SimConfig,
    load_sim_config,
    simulate_run,
)
from trc_monitor.storage.writer import STORAGES, write_recording


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``trc simulate`` to the ``trc`` sub-command parsers ``sub``."""
    p = sub.add_parser('simulate', help='full interaction model over a line: prediction table',
                       description=__doc__)
    p.add_argument('--line', required=True, help='a line of config/lines.yaml')
    p.add_argument('--vehicle', required=True, help='a vehicle of config/vehicles.yaml')
    p.add_argument('--speeds-kmh', required=True, metavar='V[,V...]',
                   help='comma-separated speeds in km/h')
    p.add_argument('--seeds', type=int, default=3, help='profiles per segment x speed (3)')
    p.add_argument('--segments', default=None, metavar='ID[,ID...]',
                   help='only these segments (default: all)')
    p.add_argument('--out', default=None, metavar='TABLE',
                   help='write the prediction table (JSON) here')
    p.add_argument('--json', action='store_true', help='print JSON instead of a table')
    p.add_argument('--bag', default=None, metavar='DIR',
                   help='also write one synthetic recording per speed (seed 0, the whole line) '
                   'as an MCAP bag DIR/LINE_<V>kmh')
    p.add_argument('--storage', choices=STORAGES, default='mcap',
                   help='storage of the --bag recordings (mcap)')
    p.add_argument('--histories', default=None, metavar='DIR',
                   help='write the time histories of every run as DIR/SEG_<V>kmh_seed<K>.npz')
    p.add_argument('--probes-m', default=None, metavar='X[,X...]',
                   help='line chainages where the histories also hold rail and slab '
                   'displacement')


def _numbers(option: str, text: str, *, lo: float, hi: float, what: str) -> list[float]:
    """A comma-separated list of numbers in the open interval (lo, hi); errors name the item."""
    out = []
    for part in text.split(','):
        try:
            v = float(part)
        except ValueError as err:
            raise InputError(f'{option}: {part!r} is not a number') from err
        if not lo < v < hi:
            raise InputError(f'{option}: {v!r} must be {what}')
        out.append(v)
    return out


def history_writer(out: Path, line: Line) -> Callable[[SegmentRun], None]:
    """A callback that writes one run's histories as a numpy .npz file (line chainages)."""
    out.mkdir(parents=True, exist_ok=True)

    def write(run: SegmentRun) -> None:
        r = run.result
        assert r is not None
        arrays: dict[str, Any] = {
            't_s': r.t_s, 'chainage_m': r.chainage_m + run.start_m,
            'carbody_acc_mps2': r.carbody_acc_mps2, 'bogie_acc_mps2': r.bogie_acc_mps2,
            'wheel_acc_mps2': r.wheel_acc_mps2, 'contact_force_n': r.contact_force_n,
            'rail_under_wheels_m': r.rail_disp_m,
            'probe_chainage_m': np.array([p.chainage_m + run.start_m for p in r.probes]),
            'probe_requested_m': np.array([p.requested_m + run.start_m for p in r.probes])}
        for i, p in enumerate(r.probes):
            arrays[f'probe{i}_t_s'] = p.t_s
            arrays[f'probe{i}_rail_m'] = p.rail_m
            arrays[f'probe{i}_slab_m'] = p.slab_m
        arrays['meta'] = np.array(json.dumps({
            'line': line.name, 'segment_id': run.segment_id, 'speed_kmh': run.speed_kmh,
            'seed': run.seed, 'wz': run.wz, 'model_version': MODEL_VERSION,
            'units': 'SI; accelerations and displacements z down; chainage in line metres'}))
        name = f'{run.segment_id}_{run.speed_kmh:g}kmh_seed{run.seed}.npz'
        try:
            np.savez_compressed(out / name, **arrays)
        except OSError as err:
            raise InputError(f'--histories: cannot write {out / name}: {err}') from err

    return write


def write_bags(out: Path, *, line: Line, vehicle: Vehicle, speeds: list[float],
               conf: SimConfig, storage: str) -> list[Path]:
    """One synthetic recording per speed: the whole line, profile seed 0, sensor seed 1."""
    paths = []
    for v in speeds:
        run = simulate_run(line=line, vehicle=vehicle, speed_kmh=v, seed=0, conf=conf)
        custom = {'trc_monitor.line': line.name, 'trc_monitor.vehicle': vehicle.name,
                  'trc_monitor.vertical_axis': '+x', 'trc_monitor.lateral_axis': '-y',
                  'trc_monitor.start_chainage_m': repr(line.start_m),
                  'trc_monitor.speed_kmh': f'{v:g}', 'trc_monitor.profile_seed': '0',
                  'trc_monitor.sensor_seed': '1', 'trc_monitor.model_version': MODEL_VERSION,
                  'trc_monitor.synthetic': 'true: made by trc simulate --bag, not a field '
                                           'recording'}
        rec = recording_from_run(run, line_start_m=line.start_m, seed=1, custom=custom)
        paths.append(write_recording(out / f'{line.name}_{v:g}kmh', rec, storage=storage))
    return paths


def run(args: argparse.Namespace) -> int:
    """Run ``trc simulate``; 0 on success (bad input raises TrcError: ``error: ...``, exit 2)."""
    speeds = _numbers('--speeds-kmh', args.speeds_kmh, lo=0.0, hi=MAX_SPEED_KMH,
                      what=f'> 0 km/h (and below {MAX_SPEED_KMH:g})')
    if args.out:
        writable_file('--out', args.out)
    for opt in ('bag', 'histories'):
        if getattr(args, opt):
            writable_dir(f'--{opt}', getattr(args, opt))
    line, vehicle = get_line(args.line), get_vehicle(args.vehicle)
    whole = line
    if args.segments:
        wanted = args.segments.split(',')
        known = {x.segment_id for x in line.segments}
        unknown = [s for s in wanted if s not in known]
        if unknown:
            raise InputError(f'--segments: {unknown[0]!r} is not a segment of {line.name}')
        line = replace(line, segments=tuple(s for s in line.segments if s.segment_id in wanted))
    longest = max(seg.end_m - seg.start_m for seg in line.segments)
    if args.bag:
        longest = max(longest, whole.end_m - whole.start_m)
    slowest = min(speeds)
    if longest / (slowest / 3.6) > SIM_MAX_RUN_S:
        raise InputError(f'--speeds-kmh {slowest:g}: {longest:g} m at {slowest:g} km/h is a '
                         f'run of {longest / (slowest / 3.6):.3g} s of simulated time; the '
                         f'limit is {SIM_MAX_RUN_S:g} s')
    if args.seeds < 1 or args.seeds > SIM_MAX_SEEDS:
        raise InputError(f'--seeds {args.seeds!r} must be in [1, {SIM_MAX_SEEDS}]')
    conf = load_sim_config()
    bags: list[Path] = []
    if args.bag:
        out = Path(args.bag)
        if out.exists() and not out.is_dir():
            raise InputError(f'--bag {str(out)!r} is a file; give a folder for the bags')
        clash = [out / f'{line.name}_{v:g}kmh' for v in speeds
                 if (out / f'{line.name}_{v:g}kmh').exists()]
        if clash:
            raise InputError(f'--bag: {clash[0]} exists; remove it or choose another folder')
    bar = Progress()
    try:
        probes = (tuple(_numbers('--probes-m', args.probes_m, lo=-math.inf, hi=math.inf,
                                 what='a finite chainage')) if args.probes_m else ())
        if probes and not args.histories:
            raise InputError('--probes-m needs --histories DIR to write the histories to')
        table = simulate_table(line=line, vehicle=vehicle, speeds_kmh=speeds,
                               seeds=args.seeds, conf=conf, progress=bar, probes_m=probes,
                               histories=history_writer(Path(args.histories), line)
                               if args.histories else None)
    finally:
        bar.close()
    if args.bag:
        bags = write_bags(Path(args.bag), line=whole, vehicle=vehicle, speeds=speeds, conf=conf,
                          storage=args.storage)
    rows = table['segments']
    if args.out:
        try:
            Path(args.out).write_text(json.dumps(table, indent=1) + '\n', encoding='utf-8')
        except OSError as err:
            raise InputError(f'--out {args.out!r}: cannot write: {err}') from err
    if args.json:
        print(json.dumps(dict(table, bags=[str(b) for b in bags]), indent=2))
    else:
        print(f'{line.name} / {vehicle.name} ({MODEL_VERSION})')
        print(f'  {"segment":<8} {"km/h":>6} {"W_z mean":>9} {"std":>6} {"seeds":>5}')
        for r in rows:
            print(f'  {r["segment_id"]:<8} {r["speed_kmh"]:>6g} {r["wz_mean"]:>9.3f} '
                  f'{r["wz_std"]:>6.3f} {r["seeds"]:>5}')
        for b in bags:
            print(f'wrote {b}')
    return 0
