"""`trc replay` of sqlite3 bags: this tree against another checkout, and the parent's wait.

Two figures, each taken from both trees in turn (interleaved, best of ``--repeat``), so that a
change of the shared machine's speed hits both alike:

* the command as a process (``python -m trc_monitor.cli replay BAG --line ... --vehicle ...``,
  reading ahead and with ``--no-read-ahead``): wall time, and Imu messages per second over it;
  the two trees' outputs must be the same bytes;
* reading ahead, in a process of its own: how long the parent (the monitor core) waited for
  the reading child's frames in all, and when the first frame came (from the replay's start).

Usage (without bags it writes bench_replay.py's two sqlite3 bags, about 1.1 GB, into a
temporary folder; ``--messages`` to make them smaller)::

    python benchmarks/bench_sqlite_pass.py --against /path/to/main-checkout [BAG ...]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

LINE, VEHICLE = 'tehran_line1', 'tehran_metro'

#: run in a child with PYTHONPATH=<tree>: one replay reading ahead, the parent's waits timed
WAIT_CODE = """
import json, sys, time
from trc_monitor.app.replay import replay_bag
from trc_monitor.storage import read_ahead as ahead
waits, start = [], [0.0]
real = ahead._receive
def timed(fd):
    t = time.perf_counter()
    out = real(fd)
    waits.append((t - start[0], time.perf_counter() - t))
    return out
ahead._receive = timed
start[0] = time.perf_counter()
res = replay_bag(sys.argv[1], overrides={'line': sys.argv[2], 'vehicle': sys.argv[3]},
                 read_ahead=True).result
total = time.perf_counter() - start[0]
print(json.dumps({'wait_s': sum(w for _, w in waits), 'first_s': waits[0][0] + waits[0][1],
                  'total_s': total, 'frames': len(waits),
                  'imu': res.report.messages.get(res.imu_topic, 0)}))
"""


def _env(tree: Path) -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=str(tree), OPENBLAS_NUM_THREADS='1')


def _check_tree(tree: Path) -> None:
    code = 'import trc_monitor; print(trc_monitor.__file__)'
    where = subprocess.run([sys.executable, '-c', code], env=_env(tree), cwd='/tmp', check=True,
                           capture_output=True, text=True).stdout.strip()
    if not Path(where).resolve().is_relative_to(tree.resolve()):
        raise SystemExit(f'{tree}: trc_monitor imported from {where}')


def process_ab(trees: dict[str, Path], bag: Path, ahead: bool, repeat: int
               ) -> tuple[dict[str, float], bool]:
    """Best wall time of the command from each tree, run in turn; whether outputs agree."""
    argv = [sys.executable, '-m', 'trc_monitor.cli', 'replay', str(bag), '--line', LINE,
            '--vehicle', VEHICLE, '--json'] + ([] if ahead else ['--no-read-ahead'])
    best = dict.fromkeys(trees, float('inf'))
    outs: dict[str, set[bytes]] = {k: set() for k in trees}
    for _ in range(repeat):
        for name, tree in trees.items():
            t0 = time.perf_counter()
            out = subprocess.run(argv, env=_env(tree), cwd='/tmp', check=True,
                                 capture_output=True).stdout
            best[name] = min(best[name], time.perf_counter() - t0)
            outs[name].add(out)
    same = all(len(o) == 1 for o in outs.values()) and len({o.pop() for o in outs.values()}) == 1
    return best, same


def wait_ab(trees: dict[str, Path], bag: Path, repeat: int) -> dict[str, dict[str, float]]:
    """The parent's total wait and first frame, best of ``repeat`` for each tree, in turn."""
    best: dict[str, dict[str, float]] = {k: {} for k in trees}
    for _ in range(repeat):
        for name, tree in trees.items():
            out = subprocess.run([sys.executable, '-c', WAIT_CODE, str(bag), LINE, VEHICLE],
                                 env=_env(tree), cwd='/tmp', check=True, capture_output=True,
                                 text=True).stdout
            got = json.loads(out.strip().splitlines()[-1])
            for key, value in got.items():
                best[name][key] = min(best[name].get(key, float('inf')), value)
    return best


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('bags', nargs='*', type=Path,
                    help='sqlite3 bags (default: the two of bench_replay.py, written here)')
    ap.add_argument('--against', required=True, type=Path, metavar='TREE',
                    help='the checkout to compare with (e.g. main)')
    ap.add_argument('--repeat', type=int, default=5)
    ap.add_argument('--messages', type=int, default=1_200_000,
                    help='Imu messages of the bags written when none are given')
    a = ap.parse_args()
    trees = {'now': Path(__file__).resolve().parents[1], 'before': a.against}
    for tree in trees.values():
        _check_tree(tree)
    with tempfile.TemporaryDirectory(prefix='trc-sqlite-pass-') as tmp:
        return _run(trees, a.bags or _bags(Path(tmp), a.messages), a.repeat)


def _bags(out: Path, n: int) -> list[Path]:
    """bench_replay.py's recording as a sqlite3 bag by rosbags' Writer and by this project's."""
    from bench_replay import recording, rosbags_bag

    from trc_monitor.storage.writer import write_recording
    rec = recording(n)
    return [rosbags_bag(out / 'r-sqlite3', rec, 'sqlite3'),
            write_recording(out / 'p-sqlite3', rec, storage='sqlite3')]


def _run(trees: dict[str, Path], bags: list[Path], repeat: int) -> int:
    for bag in bags:
        waits = wait_ab(trees, bag, repeat)
        imu = waits['now']['imu']
        print(f'{bag}: {imu} Imu messages')
        for name in trees:
            w = waits[name]
            print(f'  {name:6s} reading ahead: parent waits {w["wait_s"]:.3f} s in all, first '
                  f'frame at {w["first_s"]:.3f} s, replay {w["total_s"]:.3f} s')
        for ahead in (True, False):
            best, same = process_ab(trees, bag, ahead, repeat)
            mode = 'read-ahead   ' if ahead else 'no-read-ahead'
            print(f'  process {mode}: now {best["now"]:.3f} s ({imu / best["now"] / 1e6:.2f} M '
                  f'Imu/s), before {best["before"]:.3f} s ({imu / best["before"] / 1e6:.2f} M '
                  f'Imu/s), before/now {best["before"] / best["now"]:.3f}, outputs '
                  f'{"identical" if same else "DIFFER"}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
