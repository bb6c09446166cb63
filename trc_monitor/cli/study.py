"""``trc study GRID.yaml``: the interaction model over a parametric grid, on Dask.

Each case is simulated once and kept in ``OUT/cases/`` under a key of its inputs, the model
version and the simulation settings; a re-run (after an interruption, or with more seeds)
computes only the missing cases. The per-cell table (mean and spread over seeds) is written to
``OUT/cells.csv``. Without ``--scheduler`` a local Dask cluster with one worker process per core
is started; with it, the cases go to that cluster's workers (add workers there, not code).
"""
from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from typing import Any

from trc_monitor.app.cluster import WORKER_WAIT_S, local_workers, worker_wait
from trc_monitor.app.study.analyse import analyse
from trc_monitor.app.study.grid import load_grid
from trc_monitor.app.study.run import run_study
from trc_monitor.app.study.table import cells, cells_csv
from trc_monitor.base.errors import InputError
from trc_monitor.base.outputs import writable_dir
from trc_monitor.cli.progress import Progress


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``trc study`` to the ``trc`` sub-command parsers ``sub``."""
    p = sub.add_parser('study', help='parametric study of the interaction model (Dask)',
                       description=__doc__)
    p.add_argument('grid', help="study grid YAML (config/studies/ has the paper's)")
    p.add_argument('--out', default=None, metavar='DIR',
                   help='results folder (default: study_<name>)')
    p.add_argument('--scheduler', default=None, metavar='ADDRESS',
                   help='an existing Dask scheduler, e.g. tcp://10.0.0.5:8786')
    p.add_argument('--worker-wait', type=float, default=WORKER_WAIT_S, metavar='S',
                   help='with --scheduler: wait at most S seconds for a first worker '
                   f'({WORKER_WAIT_S:g})')
    p.add_argument('--workers', type=int, default=None,
                   help='local worker processes (default: the cores)')
    p.add_argument('--seeds', type=int, default=None, help="override the grid's seeds")
    p.add_argument('--max-cases', type=int, default=None,
                   help='stop after this many new cases (resume later)')
    p.add_argument('--json', action='store_true', help='print a JSON summary')


def run(args: argparse.Namespace) -> int:
    """Run ``trc study``; 0 on success (bad input raises TrcError: ``error: ...``, exit 2)."""
    grid = load_grid(args.grid)
    if args.seeds is not None:
        if args.seeds < 1:
            raise InputError(f'--seeds {args.seeds!r} must be >= 1')
        grid = replace(grid, seeds=args.seeds)
        grid.check_size()
    if args.max_cases is not None and args.max_cases < 1:
        raise InputError(f'--max-cases {args.max_cases!r} must be >= 1')
    local_workers(args.workers)
    worker_wait(args.worker_wait)
    out = writable_dir('--out', args.out or f'study_{grid.name}')
    bar = Progress('study')
    t0 = time.monotonic()
    try:
        results, ran = run_study(grid, out, scheduler=args.scheduler, workers=args.workers,
                                 max_cases=args.max_cases, worker_wait_s=args.worker_wait,
                                 progress=bar)
    finally:
        bar.close()
    wall = time.monotonic() - t0
    cs = cells(results)
    total = grid.n_cases
    summary: dict[str, Any] = {'study': grid.name, 'out': str(out), 'cases': total,
                               'done': len(results), 'ran_now': ran, 'wall_s': round(wall, 1),
                               'cells': len(cs), 'complete': len(results) == total}
    if summary['complete']:
        summary.update(analyse(grid, cs, out))
    else:
        (out / 'cells.csv').write_text(cells_csv(cs), encoding='utf-8')
    (out / 'study.json').write_text(json.dumps(summary, indent=1) + '\n', encoding='utf-8')
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        print(f'{grid.name}: {len(results)}/{total} cases done ({ran} now, {wall:.0f} s); '
              f'{len(cs)} cells in {out / "cells.csv"}')
        if summary['complete']:
            print(f'report: {out / "report.html"}; findings: {out / "findings.md"}'
                  + (f'; refit: {out / "refit.json"} (chosen form '
                     f'{summary["chosen_form"]})' if 'chosen_form' in summary else ''))
            for name in summary['disagreements']:
                print(f'  disagrees with the paper: {name}')
    return 0
