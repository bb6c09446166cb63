"""The monitor core alone (issue 18): ``MonitorCore`` fed pre-decoded 8 s slices, as by replay.

The recording is :func:`bench_replay.recording` (640 Hz Imu, 50 Hz odometry, the train lapping
the 1 km Tehran line), cut into slices of 8 s of log time the way ``trc replay`` pushes them:
per slice ``push_odometry_many`` then ``push_imu``, and ``finish`` at the end. Nothing is read
from a bag: this times the core only.

The baseline is another tree of this repository (default: a ``git worktree`` of ``main`` made
in a temporary folder), run in a child process; the tree under test runs in another child.
The two alternate, ``--rounds`` times, each child timing ``--repeat`` runs: the best of each
side is reported (wall time; the process's CPU time alongside, less disturbed by other load
on a shared machine), with msg/s, the ratio and the load average. Every child also prints a digest
of every record the core returned (windows, blocks, traverses, alerts, ISO 2631 results and
counters, ``repr`` of floats, so to the last bit); the run fails unless both trees agree.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
SLICE_NS = 8_000_000_000


def _child(n: int, repeat: int) -> None:
    """In the child: build the slices, time the core ``repeat`` times, print JSON."""
    import numpy as np
    from bench_replay import CFG, recording

    import trc_monitor
    from trc_monitor.monitor.config import make_store
    from trc_monitor.monitor.core import MonitorCore, MonitorOutput

    rec = recording(n)
    ti, to = rec.imu_stamp_ns, rec.odom_stamp_ns
    edges = np.arange(min(ti[0], to[0]), max(ti[-1], to[-1]) + SLICE_NS, SLICE_NS)
    ci, co = np.searchsorted(ti, edges), np.searchsorted(to, edges)
    data = [(ti[a:b], rec.accel_mps2[a:b], to[c:d], rec.speed_mps[c:d], rec.pose_x_m[c:d])
            for a, b, c, d in zip(ci[:-1], ci[1:], co[:-1], co[1:])]

    def go() -> tuple[MonitorCore, MonitorOutput]:
        core = MonitorCore(CFG.settings, CFG.line, make_store(CFG))
        out = MonitorOutput()
        for t, a, tod, v, x in data:
            out.extend(core.push_odometry_many(tod, speed_mps=v, pose_x_m=x))
            out.extend(core.push_imu(t, a))
        out.extend(core.finish())
        return core, out

    go()                                   # caches, first calls
    times, cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        core, out = go()
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    h = hashlib.sha256()
    for part in (out.indices, out.blocks, out.segments, out.alerts,
                 sorted(core.iso2631().items()), sorted(core.counters().items())):
        for rec_ in part:
            h.update(repr(rec_).encode())
    print(json.dumps({'times': times, 'cpu': cpu, 'digest': h.hexdigest(),
                      'windows': len(out.indices), 'blocks': len(out.blocks),
                      'segments': len(out.segments),
                      'messages': int(ti.size + to.size), 'imu': int(ti.size),
                      'package': str(Path(trc_monitor.__file__).parent)}))


def _run(tree: Path, n: int, repeat: int) -> dict[str, Any]:
    env = dict(os.environ, PYTHONPATH=str(tree))
    res = subprocess.run([sys.executable, str(HERE / 'bench_core.py'), '--child', str(n),
                          str(repeat)], env=env, cwd=str(tree), capture_output=True, text=True,
                         check=False)
    if res.returncode:
        raise RuntimeError(f'{tree}: {res.stderr.strip().splitlines()[-1:]}')
    got: dict[str, Any] = json.loads(res.stdout.strip().splitlines()[-1])
    if not Path(got['package']).resolve().is_relative_to(tree.resolve()):
        raise RuntimeError(f'{tree}: trc_monitor was imported from {got["package"]}')
    return got


def _load() -> str:
    return ' '.join(f'{v:.2f}' for v in os.getloadavg())


def main() -> None:
    if len(sys.argv) == 4 and sys.argv[1] == '--child':
        _child(int(sys.argv[2]), int(sys.argv[3]))
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--messages', type=int, default=1_200_000, help='Imu messages (640 Hz)')
    ap.add_argument('--baseline', default='main',
                    help='git ref of the baseline (checked out in a temporary worktree), or '
                         'the path of a tree')
    ap.add_argument('--rounds', type=int, default=3, help='alternations of the two trees')
    ap.add_argument('--repeat', type=int, default=3, help='timed runs per child')
    ap.add_argument('--quick', action='store_true', help='200 k messages, 2 rounds of 2')
    a = ap.parse_args()
    if a.quick:
        a.messages, a.rounds, a.repeat = 200_000, 2, 2
    with tempfile.TemporaryDirectory(prefix='bench-core-') as tmp:
        base = Path(a.baseline)
        made = False
        if not base.is_dir():
            base = Path(tmp) / 'baseline'
            subprocess.run(['git', '-C', str(REPO), 'worktree', 'add', '--detach', '-q',
                            str(base), a.baseline], check=True)
            made = True
        try:
            _compare(base, a.messages, a.rounds, a.repeat, a.baseline)
        finally:
            if made:
                subprocess.run(['git', '-C', str(REPO), 'worktree', 'remove', '--force',
                                str(base)], check=False)


def _compare(base: Path, n: int, rounds: int, repeat: int, label: str) -> None:
    print(f'core alone: {n} Imu messages at 640 Hz + odometry at 50 Hz, slices of 8 s; '
          f'{rounds} rounds x {repeat} runs; load {_load()}')
    best = {'baseline': float('inf'), 'this tree': float('inf')}
    best_cpu = dict(best)
    info: dict[str, dict[str, Any]] = {}
    ratios = []
    for r in range(rounds):
        pair = {}
        for name, tree in (('baseline', base), ('this tree', REPO)):
            got = _run(tree, n, repeat)
            info[name] = got
            pair[name] = min(got['times'])
            best[name] = min(best[name], pair[name])
            best_cpu[name] = min(best_cpu[name], min(got['cpu']))
        ratios.append(pair['baseline'] / pair['this tree'])
        print(f'  round {r + 1}: baseline {pair["baseline"]:.3f} s, this tree '
              f'{pair["this tree"]:.3f} s, x{ratios[-1]:.2f}; load {_load()}')
    old, new = info['baseline'], info['this tree']
    msgs = new['messages']
    print(f'  {new["windows"]} windows, {new["blocks"]} blocks, {new["segments"]} traverses')
    for name in best:
        print(f'  {name:10s} ({label if name == "baseline" else "HEAD+work"}): best '
              f'{best[name]:.3f} s, {msgs / best[name] / 1e6:.2f} M msg/s, '
              f'{best[name] / msgs * 1e6:.3f} us/msg; CPU time best {best_cpu[name]:.3f} s')
    print(f'  ratio of bests x{best["baseline"] / best["this tree"]:.2f} '
          f'(per round x{min(ratios):.2f}-x{max(ratios):.2f}; of CPU times '
          f'x{best_cpu["baseline"] / best_cpu["this tree"]:.2f}); load {_load()}')
    if old['digest'] != new['digest']:
        raise SystemExit('the two trees gave different records')
    print('  records identical (digest of every repr)')


if __name__ == '__main__':
    main()
