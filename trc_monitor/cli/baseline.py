"""``trc fleet-baseline DATASET --line L --out baseline.json``: each segment's normal W_z.

Fits, per segment of the line, ``ln W_z`` linear in ``ln V`` with a vehicle effect, robustly
(Huber), from the dataset's complete, valid traverses, and writes the fit, its robust spread,
count and speed range, and its provenance. The monitor uses it with ``prediction_source:
baseline`` (``trc replay --baseline``, ``trc fleet --baseline``). The method is in
:mod:`trc_monitor.app.fleet.baseline`.
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from trc_monitor.base.errors import InputError
from trc_monitor.base.outputs import writable_file


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``trc fleet-baseline`` and its options."""
    p = sub.add_parser('fleet-baseline', help="each segment's normal W_z from a fleet dataset",
                       description=__doc__)
    p.add_argument('dataset', help='a trc fleet dataset folder')
    p.add_argument('--line', required=True, help='the line to fit')
    p.add_argument('--out', required=True, metavar='BASELINE.json', help='the file to write')
    p.add_argument('--since', default=None, metavar='YYYY-MM-DD',
                   help='first day (UTC) of traverses used')
    p.add_argument('--until', default=None, metavar='YYYY-MM-DD',
                   help='last day (UTC) of traverses used')
    p.add_argument('--exclude-flagged', action='store_true',
                   help='leave out the segments the degradation rule flags (they fall back)')
    p.add_argument('--min-traverses', type=int, default=20,
                   help='fewer and a segment falls back to the next source (20)')
    p.add_argument('--json', action='store_true', help='print the baseline as JSON')
    p.set_defaults(command='fleet-baseline')


def run(args: argparse.Namespace) -> int:
    """Fit the baseline and write it; 0 on success (bad input: ``error: ...``, exit 2)."""
    from trc_monitor.app.fleet.baseline import fit_baseline
    from trc_monitor.prediction.baseline import baseline_to_dict
    writable_file('--out', args.out)
    dataset = Path(args.dataset)
    if not dataset.is_dir():
        raise InputError(f'{args.dataset}: not a folder (a trc fleet dataset)')
    b = fit_baseline(dataset, line=args.line, since=args.since, until=args.until,
                     exclude_flagged=args.exclude_flagged, min_traverses=args.min_traverses)
    doc = baseline_to_dict(b)
    text = json.dumps(doc, indent=1)
    try:
        Path(args.out).write_text(text + '\n', encoding='utf-8')
    except OSError as err:
        raise InputError(f'--out {args.out!r}: cannot write: {err}') from err
    if args.json:
        print(text)
    else:
        p = b.provenance
        print(f'{b.line}: {len(b.segments)} segments fitted from {p["n_traverses"]} traverses '
              f'of {p["n_bags"]} bags ({p["first_date"]} to {p["last_date"]})')
        for seg in b.segments.values():
            print(f'  {seg.segment_id:<6} W_z {math.exp(seg.ln_wz_ref):.3f} at '
                  f'{seg.speed_ref_mps * 3.6:.1f} km/h  exponent {seg.speed_exponent:+.2f}  '
                  f'spread {100 * seg.spread:.1f} %  n {seg.n}')
        for sid, why in b.fallback.items():
            print(f'  {sid:<6} falls back to the next source: {why}')
        print(f'baseline: {args.out}')
    return 0
