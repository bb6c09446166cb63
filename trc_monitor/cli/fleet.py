"""``trc fleet``, ``trc fleet-synth``: many recordings into one Parquet dataset.

``trc fleet INPUTS... --out DATASET`` replays every bag not yet in the dataset (by content
hash and pipeline version) on Dask and writes per-window and per-traverse tables, partitioned
by line and date. ``trc fleet-synth OUT --trains N --days M`` makes a synthetic fleet from a
sample bag, optionally with degrading segments. The rules for a bag's vehicle, run and line
are in :mod:`trc_monitor.app.fleet.sources`; the dataset's layout and schema in docs/fleet.md.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from trc_monitor.app.cluster import WORKER_WAIT_S, local_workers, worker_wait
from trc_monitor.base.errors import InputError
from trc_monitor.base.outputs import writable_dir, writable_file
from trc_monitor.base.resources import sample_bag
from trc_monitor.cli.progress import Progress

#: the sample recording ``trc fleet-synth`` resamples unless ``--base`` names another
SAMPLE_BAG = 'isfahan_line1_50kmh'


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``trc fleet``, ``trc fleet-synth`` and ``trc fleet-report`` to the parsers ``sub``."""
    p = sub.add_parser('fleet', help='many bags into one Parquet dataset (Dask)',
                       description=__doc__)
    p.add_argument('inputs', nargs='+', help='bags, folders of bags, or globs')
    p.add_argument('--out', required=True, metavar='DATASET', help='the dataset folder')
    p.add_argument('--line', default=None, help='line of bags that name none')
    p.add_argument('--mapping', default=None, metavar='YAML',
                   help='bag glob -> vehicle_id, run_id, line')
    p.add_argument('--scheduler', default=None, metavar='ADDRESS',
                   help='an existing Dask scheduler')
    p.add_argument('--worker-wait', type=float, default=WORKER_WAIT_S, metavar='S',
                   help='with --scheduler: wait at most S seconds for a first worker '
                   f'({WORKER_WAIT_S:g})')
    p.add_argument('--workers', type=int, default=None, help='local workers (the cores)')
    p.add_argument('--max-bags', type=int, default=None,
                   help='send at most this many bags to the workers')
    p.add_argument('--rehash', action='store_true',
                   help='have the workers hash every bag (trust no size and mtime)')
    p.add_argument('--baseline', default=None, metavar='BASELINE.json',
                   help='compare with this fleet baseline first (trc fleet-baseline)')
    p.add_argument('--fallback', default='paper_model', metavar='SOURCES',
                   help="with --baseline: the sources after it ('paper_model')")
    p.add_argument('--json', action='store_true', help='print a JSON summary')
    p.set_defaults(command='fleet')
    s = sub.add_parser('fleet-synth', help='a synthetic fleet from a sample bag',
                       description=__doc__)
    s.add_argument('out', help='folder for the bags')
    s.add_argument('--base', default=None,
                   help='the bag to resample (default: the sample bags/isfahan_line1_50kmh)')
    s.add_argument('--trains', type=int, default=4)
    s.add_argument('--days', type=int, default=5)
    s.add_argument('--vehicle-spread', type=float, default=0.10,
                   help='vehicle factors spread over 1 +- this (0.10)')
    s.add_argument('--degrade', default='', metavar='SEG:RATE[,SEG:RATE]',
                   help='segments whose vertical acceleration grows by RATE per day')
    s.add_argument('--step', default='', metavar='SEG:DAY:SIZE[,...]',
                   help='segments whose vertical acceleration steps up by SIZE from DAY on')
    s.add_argument('--seed', type=int, default=0)
    s.set_defaults(command='fleet-synth')
    r = sub.add_parser('fleet-report', help='trends, degradation and vehicles of a dataset',
                       description=__doc__)
    r.add_argument('dataset', help='a trc fleet dataset folder')
    r.add_argument('--out', default='fleet_report.html', metavar='HTML',
                   help='the report (figures beside it)')
    r.add_argument('--line', default=None, help='only this line')
    r.add_argument('--alpha', type=float, default=0.05,
                   help='fleet-wide false-alarm probability of the trend test (0.05)')
    r.add_argument('--min-rise', type=float, default=0.02,
                   help='smallest rise of W_z over the span that is flagged (0.02)')
    r.add_argument('--evaluation', default=None, metavar='JSON',
                   help='add the bar chart of benchmarks/bench_baseline_eval.py --json')
    r.add_argument('--json', action='store_true', help='print the results as JSON')
    r.set_defaults(command='fleet-report')


def _degrade(text: str) -> dict[str, float]:
    out = {}
    for part in filter(None, text.split(',')):
        sid, _, rate = part.partition(':')
        try:
            out[sid] = float(rate)
        except ValueError as err:
            raise InputError(f'--degrade: {part!r} is not SEG:RATE') from err
    return out


def _step(text: str) -> dict[str, tuple[int, float]]:
    out = {}
    for part in filter(None, text.split(',')):
        bits = part.split(':')
        try:
            if len(bits) != 3:
                raise ValueError(part)
            out[bits[0]] = (int(bits[1]), float(bits[2]))
        except ValueError as err:
            raise InputError(f'--step: {part!r} is not SEG:DAY:SIZE') from err
    return out


def run(args: argparse.Namespace) -> int:
    """Run ``trc fleet``, ``trc fleet-synth`` or ``trc fleet-report``; 0 on success.

    Bad input raises TrcError (``trc`` prints ``error: ...`` and exits 2).
    """
    if args.command == 'fleet-report':
        from trc_monitor.app.fleet.report import fleet_report
        if not 0 < args.alpha < 1 or args.min_rise < 0:
            raise InputError(f'--alpha {args.alpha!r} must be in (0, 1) and --min-rise '
                             f'{args.min_rise!r} >= 0')
        writable_file('--out', args.out)
        evaluation = None
        if args.evaluation:
            try:
                evaluation = json.loads(Path(args.evaluation).read_text(encoding='utf-8'))
                names = list(evaluation['results'])
                for n in names:
                    float(evaluation['results'][n]['false_alarms_per_1000'])
            except (OSError, ValueError, KeyError, TypeError) as err:
                raise InputError(f'--evaluation {args.evaluation!r}: not a '
                                 f'bench_baseline_eval.py result: {err!r}') from err
        res = fleet_report(Path(args.dataset), Path(args.out), line=args.line,
                           alpha=args.alpha, min_rise=args.min_rise, evaluation=evaluation)
        if args.json:
            print(json.dumps(res, indent=1))
        else:
            for ln, r in res.items():
                print(f'{ln}: {r["traverses"]} traverses; flagged: '
                      + (', '.join(r['flagged']) or 'none'))
                for seg in r['segments'][:5]:
                    print(f'  {seg["segment"]:<6} latest {seg["latest"]:.3f}  '
                          f'{seg["slope_pct_per_day"]:+.2f} %/day  p {seg["p_value"]:.2g}'
                          + ('  FLAGGED' if seg['flagged'] else ''))
            print(f'report: {args.out}')
        return 0
    if args.command == 'fleet-synth':
        from trc_monitor.app.fleet.synth import FleetSpec, make_fleet
        writable_dir('out', args.out)
        spec = FleetSpec(trains=args.trains, days=args.days, vehicle_spread=args.vehicle_spread,
                         degrade=_degrade(args.degrade), step=_step(args.step),
                         seed=args.seed)
        base = args.base or str(sample_bag(SAMPLE_BAG))
        paths = make_fleet(base, args.out, spec)
        print(f'wrote {len(paths)} bags into {args.out}')
        return 0
    from trc_monitor.app.fleet.pipeline import run_fleet
    from trc_monitor.app.fleet.sources import expand_inputs, load_mapping
    if args.max_bags is not None and args.max_bags < 1:
        raise InputError(f'--max-bags {args.max_bags!r} must be >= 1')
    local_workers(args.workers)
    worker_wait(args.worker_wait)
    writable_dir('--out', args.out)
    bags = expand_inputs(args.inputs)
    if not bags:
        raise InputError('no bags in ' + ' '.join(args.inputs))
    params = {}
    if args.baseline:
        from trc_monitor.prediction.baseline import read_baseline
        read_baseline(args.baseline)          # a bad file is one error here, not N skips
        params = {'prediction_source': 'baseline', 'prediction_baseline': args.baseline,
                  'prediction_fallback': args.fallback}
    bar = Progress('fleet')
    try:
        s = run_fleet(bags, Path(args.out), mapping=load_mapping(args.mapping),
                      default_line=args.line, params=params, scheduler=args.scheduler,
                      workers=args.workers, max_bags=args.max_bags, rehash=args.rehash,
                      worker_wait_s=args.worker_wait, progress=bar)
    finally:
        bar.close()
    doc = {'bags': s.bags, 'done_before': s.done_before, 'done_now': s.done_now,
           'skipped': [{'bag': b, 'reason': r} for b, r in s.skipped],
           'messages': s.messages, 'replaced': s.replaced, 'hashed': s.hashed,
           'recognised': s.recognised, 'wall_s': round(s.wall_s, 2)}
    if args.json:
        print(json.dumps(doc, indent=1))
    else:
        print(f'{s.bags} bags: {s.done_now} processed now, {s.done_before} already in '
              f'{args.out}, {len(s.skipped)} skipped ({s.wall_s:.1f} s)'
              + (f'; {s.replaced} earlier versions of rewritten bags replaced'
                 if s.replaced else '')
              + (f'; {s.recognised} found in the dataset by their hash (renamed, copied or '
                 'touched)' if s.recognised else ''))
        for b, r in s.skipped:
            print(f'  skipped {b}: {r}')
    return 0
