"""`trc fleet` from two checkouts over the same bags: every output hashed, equal or not.

Each tree (``--against`` first, then this checkout) runs ``python -m trc_monitor.cli fleet
FLEET --out DATASET --workers 2`` in a fresh dataset under ``--work``, with the tree on
``PYTHONPATH``. Three digests per dataset: the rows of every Parquet file read back (path,
schema and the rows as JSON), the bytes of every Parquet file, and every state file without
its ``wall_s``. Exit 0 when both trees give the same three, 1 otherwise.

    python benchmarks/check_fleet_same.py --fleet DIR --against /tmp/trc-main

(a fleet from ``trc fleet-synth``; the other tree e.g. ``git worktree add --detach
/tmp/trc-main main``).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pyarrow.parquet as pq

ROOT = Path(__file__).resolve().parents[1]


def digest(dataset: Path) -> dict[str, object]:
    """The digests of a dataset's rows, Parquet bytes and state files, and its counts."""
    rows, raw, state = hashlib.sha256(), hashlib.sha256(), hashlib.sha256()
    n = files = 0
    for f in sorted(dataset.rglob('*.parquet')):
        rel = str(f.relative_to(dataset)).encode()
        table = pq.read_table(f)
        rows.update(rel + b'\0' + str(table.schema).encode() + b'\0'
                    + json.dumps(table.to_pylist(), sort_keys=True).encode())
        raw.update(rel + b'\0' + f.read_bytes())
        n += table.num_rows
        files += 1
    for f in sorted((dataset / '_state').glob('*.json')):
        doc = json.loads(f.read_text(encoding='utf-8'))
        doc.pop('wall_s', None)
        state.update(f.name.encode() + json.dumps(doc, sort_keys=True).encode())
    return {'rows': rows.hexdigest(), 'parquet': raw.hexdigest(), 'state': state.hexdigest(),
            'n_rows': n, 'files': files}


def run_tree(tree: Path, fleet: str, out: Path) -> dict[str, object]:
    """``trc fleet`` of ``tree`` over ``fleet`` into a fresh ``out``; its digests."""
    shutil.rmtree(out, ignore_errors=True)
    env = dict(os.environ, PYTHONPATH=str(tree))
    p = subprocess.run([sys.executable, '-m', 'trc_monitor.cli', 'fleet', fleet, '--out',
                        str(out), '--workers', '2', '--json'], env=env, cwd=out.parent,
                       capture_output=True, text=True)
    if p.returncode:
        raise SystemExit(f'{tree}: trc fleet exited {p.returncode}: {p.stderr[-2000:]}')
    return digest(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--fleet', required=True, help='the folder of bags')
    ap.add_argument('--against', required=True, help='the other checkout (e.g. main)')
    ap.add_argument('--work', default=None, help='where the datasets go (default: a temp dir)')
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix='trc-same-') as tmp:
        work = Path(a.work or tmp)
        work.mkdir(parents=True, exist_ok=True)
        got = {}
        for name, tree in (('against', Path(a.against).resolve()), ('this', ROOT)):
            got[name] = run_tree(tree, a.fleet, work / f'ds-{name}')
            print(f'{name:8s} {tree}: {json.dumps(got[name])}', flush=True)
    same = got['against'] == got['this']
    print('IDENTICAL' if same else 'DIFFERENT')
    return 0 if same else 1


if __name__ == '__main__':
    raise SystemExit(main())
