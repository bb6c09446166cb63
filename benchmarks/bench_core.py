"""The monitor core alone (issue 18): ``MonitorCore`` fed pre-decoded slices, as by replay.

The recording is :func:`bench_replay.recording` (640 Hz Imu, 50 Hz odometry, the train lapping
the 1 km Tehran line), cut into slices of log time the way ``trc replay`` pushes them (16 s,
``replay.SLICE_S``, unless ``--slice-s`` says otherwise):
per slice ``push_odometry_many`` then ``push_imu``, and ``finish`` at the end. Nothing is read
from a bag: this times the core only.

The baseline is another tree of this repository (default: a ``git worktree`` of ``main`` made
in a temporary folder), run in a child process; the tree under test runs in another child.
Both children build the slices and make one untimed run, then time one run each in turn,
``--pairs`` times (so a change of load hits both alike): the best of each side is reported
(wall time, the process's CPU time alongside), with msg/s, the ratio of the bests, the spread
of the per-pair ratios and the load average. Each child then gives a digest of every record
the core returned (windows, blocks, traverses, alerts, ISO 2631-1 results and counters,
``repr`` of floats, so to the last bit), and the same of a spoilt copy of the data pushed in
random sizes (:func:`_messy`); the run fails unless both trees agree on both.

The children inherit the environment, so OpenBLAS runs as many threads as the machine has
cores, as in a script or notebook that imports the core; ``--blas-threads N`` sets
``OPENBLAS_NUM_THREADS`` for both, as ``trc replay`` does (N = 1). ``--busy K`` keeps K other
processes spinning for the whole run (a machine with other work on it, as a fleet box or a
train's computer is), so the effect of load on both trees is measured alike.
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
SLICE_S = 16.0


def _child(n: int, slice_ns: int) -> None:
    """In a child: build the slices, then one timed run per ``run`` line read; ``info`` prints
    the digest of the last run's records; JSON lines out."""
    import numpy as np
    from bench_replay import CFG, recording

    import trc_monitor
    from trc_monitor.monitor.config import make_store
    from trc_monitor.monitor.core import MonitorCore, MonitorOutput

    rec = recording(n)
    ti, to = rec.imu_stamp_ns, rec.odom_stamp_ns
    edges = np.arange(min(ti[0], to[0]), max(ti[-1], to[-1]) + slice_ns, slice_ns)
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

    core, out = go()                       # caches, first calls
    print(json.dumps({'ready': True}), flush=True)
    for line in sys.stdin:
        if line.strip() == 'messy':
            print(json.dumps({'digest': _messy(rec)}), flush=True)
            continue
        if line.strip() == 'run':
            t0, c0 = time.perf_counter(), time.process_time()
            core, out = go()
            print(json.dumps({'wall': time.perf_counter() - t0,
                              'cpu': time.process_time() - c0}), flush=True)
            continue
        h = hashlib.sha256()
        for part in (out.indices, out.blocks, out.segments, out.alerts,
                     sorted(core.counters().items())):
            for rec_ in part:
                h.update(repr(rec_).encode())
        iso = {k: None if v is None else {f: x for f, x in vars(v).items()
                                          if isinstance(x, float)}
               for k, v in core.iso2631().items()}
        print(json.dumps({'digest': h.hexdigest(), 'iso': iso, 'windows': len(out.indices),
                          'blocks': len(out.blocks), 'segments': len(out.segments),
                          'messages': int(ti.size + to.size),
                          'package': str(Path(trc_monitor.__file__).parent)}), flush=True)


def _messy(rec: Any) -> str:
    """The digest of every record of the core fed a spoilt copy of the first 300 k samples, in
    pushes of random sizes, with a lateral axis and without one: jittered, swapped and
    repeated stamps, NaN and out-of-range samples, outlier stamps, a gap, a hole, a restart and
    a backward clock jump; odometry with NaN, out-of-range poses and swapped stamps."""
    from dataclasses import replace

    import numpy as np
    from bench_replay import CFG

    from trc_monitor.monitor.axes import AxisMap
    from trc_monitor.monitor.config import make_store
    from trc_monitor.monitor.core import MonitorCore

    rng = np.random.default_rng(5)
    n = min(300_000, rec.imu_stamp_ns.size)
    ti, a = rec.imu_stamp_ns[:n].copy(), rec.accel_mps2[:n].copy()
    ti += rng.normal(0, 3e5, n).astype(np.int64)
    sw = rng.integers(0, n - 1, 300)
    ti[sw], ti[sw + 1] = ti[sw + 1], ti[sw].copy()
    d = rng.integers(1, n, 100)
    ti[d] = ti[d - 1]
    a[rng.integers(0, n, 50)] = np.nan
    a[rng.integers(0, n, 50), 1] = 1e5
    ti[rng.integers(0, n, 5)] += 10 ** 12                     # outlier stamps
    ti[n // 3:] += 80_000_000                                 # a gap (filled samples)
    ti[n // 2:] += 12_000_000_000                             # a restart of the grid
    ti[5 * n // 6:] -= 60_000_000_000                         # a backward clock jump
    keep = np.ones(n, bool)
    keep[2 * n // 3:2 * n // 3 + 3000] = False                # a hole
    ti, a = ti[keep], a[keep]
    to, v, x = rec.odom_stamp_ns.copy(), rec.speed_mps.copy(), rec.pose_x_m.copy()
    v[rng.integers(0, to.size, 20)] = np.nan
    x[rng.integers(0, to.size, 5)] = 1e9
    sw = rng.integers(0, to.size - 1, 30)
    to[sw], to[sw + 1] = to[sw + 1], to[sw].copy()
    h = hashlib.sha256()
    for lateral in ('+y', 'none'):
        settings = replace(CFG.settings, axes=AxisMap(vertical='+z', lateral=lateral))
        core = MonitorCore(settings, CFG.line, make_store(CFG))
        outs, i, j = [], 0, 0
        for size in rng.integers(1, 9000, 2000).tolist():
            if i >= ti.size:
                break
            outs.append(core.push_imu(ti[i:i + size], a[i:i + size]))
            k = size // 12 + 1
            outs.append(core.push_odometry_many(to[j:j + k], speed_mps=v[j:j + k],
                                                pose_x_m=x[j:j + k]))
            i, j = i + size, j + k
        outs.append(core.finish())
        for o in outs:
            for part in (o.indices, o.blocks, o.segments, o.alerts):
                for r in part:
                    h.update(repr(r).encode())
        h.update(repr(sorted(core.iso2631().items())).encode())
        h.update(repr(sorted(core.counters().items())).encode())
    return h.hexdigest()


class _Tree:
    """A child process running the core of one tree (its ``trc_monitor`` first on the path)."""

    def __init__(self, tree: Path, n: int, slice_ns: int, blas_threads: int | None) -> None:
        self.tree = tree
        env = dict(os.environ, PYTHONPATH=str(tree))
        if blas_threads is not None:
            env['OPENBLAS_NUM_THREADS'] = str(blas_threads)
        self.proc = subprocess.Popen([sys.executable, str(HERE / 'bench_core.py'), '--child',
                                      str(n), str(slice_ns)], env=env, cwd=str(tree), text=True,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        self.ask(None)

    def ask(self, line: str | None) -> dict[str, Any]:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        if line is not None:
            self.proc.stdin.write(line + '\n')
            self.proc.stdin.flush()
        got = self.proc.stdout.readline()
        if not got:
            raise RuntimeError(f'{self.tree}: the child ended (rc {self.proc.wait()})')
        answer: dict[str, Any] = json.loads(got)
        return answer

    def close(self) -> None:
        if self.proc.stdin is not None:
            self.proc.stdin.close()
        self.proc.wait()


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
    ap.add_argument('--pairs', type=int, default=10,
                    help='timed runs of each tree, alternating baseline / this tree')
    ap.add_argument('--quick', action='store_true', help='200 k messages, 6 pairs')
    ap.add_argument('--slice-s', type=float, default=SLICE_S,
                    help='seconds of log time per push (replay: 16)')
    ap.add_argument('--busy', type=int, default=0, metavar='K',
                    help='other processes kept spinning during the run (default 0)')
    ap.add_argument('--blas-threads', type=int, default=None, metavar='N',
                    help='OPENBLAS_NUM_THREADS of both children (default: inherited)')
    a = ap.parse_args()
    if not 0.001 <= a.slice_s <= 600.0:
        ap.error(f'--slice-s {a.slice_s:g} must be in [0.001, 600]')
    if a.blas_threads is not None and not 1 <= a.blas_threads <= 64:
        ap.error(f'--blas-threads {a.blas_threads} must be in [1, 64]')
    if not 0 <= a.busy <= 16:
        ap.error(f'--busy {a.busy} must be in [0, 16]')
    if a.quick:
        a.messages, a.pairs = 200_000, 6
    with tempfile.TemporaryDirectory(prefix='bench-core-') as tmp:
        base = Path(a.baseline)
        made = False
        if not base.is_dir():
            base = Path(tmp) / 'baseline'
            subprocess.run(['git', '-C', str(REPO), 'worktree', 'add', '--detach', '-q',
                            str(base), a.baseline], check=True)
            made = True
        spin = [subprocess.Popen([sys.executable, '-c', 'while True: pass'])
                for _ in range(a.busy)]
        try:
            if spin:
                print(f'{len(spin)} other process(es) spinning')
            _compare(base, a.messages, a.pairs, a.baseline, int(round(a.slice_s * 1e9)),
                     a.blas_threads)
        finally:
            for proc in spin:
                proc.kill()
                proc.wait()
            if made:
                subprocess.run(['git', '-C', str(REPO), 'worktree', 'remove', '--force',
                                str(base)], check=False)


def _compare(base: Path, n: int, pairs: int, label: str, slice_ns: int,
             blas_threads: int | None) -> None:
    threads = (f'OPENBLAS_NUM_THREADS={blas_threads}' if blas_threads is not None else
               f'OPENBLAS_NUM_THREADS={os.environ.get("OPENBLAS_NUM_THREADS", "(unset)")}')
    print(f'core alone: {n} Imu messages at 640 Hz + odometry at 50 Hz, slices of '
          f'{slice_ns / 1e9:g} s, {threads}; {pairs} runs of each tree, alternating; '
          f'load {_load()}')
    trees = {'baseline': _Tree(base, n, slice_ns, blas_threads),
             'this tree': _Tree(REPO, n, slice_ns, blas_threads)}
    try:
        runs: dict[str, list[dict[str, float]]] = {k: [] for k in trees}
        for _ in range(pairs):
            for name, tree in trees.items():
                runs[name].append(tree.ask('run'))
        info = {name: tree.ask('info') for name, tree in trees.items()}
        messy = {name: tree.ask('messy')['digest'] for name, tree in trees.items()}
    finally:
        for tree in trees.values():
            tree.close()
    for name, got in info.items():
        home = trees[name].tree.resolve()
        if not Path(got['package']).resolve().is_relative_to(home):
            raise RuntimeError(f'{name}: trc_monitor was imported from {got["package"]}')
    msgs = info['this tree']['messages']
    new = info['this tree']
    print(f'  {new["windows"]} windows, {new["blocks"]} blocks, {new["segments"]} traverses, '
          f'{msgs} messages')
    best = {k: min(r['wall'] for r in v) for k, v in runs.items()}
    cpu = {k: min(r['cpu'] for r in v) for k, v in runs.items()}
    for name in runs:
        print(f'  {name:10s} ({label if name == "baseline" else "working tree"}): best '
              f'{best[name]:.3f} s (CPU {cpu[name]:.3f} s), {msgs / best[name] / 1e6:.2f} M '
              f'msg/s, {best[name] / msgs * 1e6:.3f} us/msg')
    ratios = sorted(b['wall'] / t['wall'] for b, t in zip(runs['baseline'], runs['this tree']))
    print(f'  ratio of bests x{best["baseline"] / best["this tree"]:.2f}, of CPU times '
          f'x{cpu["baseline"] / cpu["this tree"]:.2f}; per pair x{ratios[0]:.2f}-'
          f'x{ratios[-1]:.2f}, median x{ratios[len(ratios) // 2]:.2f}; load {_load()}')
    if info['baseline']['digest'] != new['digest']:
        raise SystemExit('the two trees gave different records')
    if messy['baseline'] != messy['this tree']:
        raise SystemExit('the two trees gave different records on the spoilt data')
    print('  records identical (digest of every repr), and on the spoilt data (random pushes, '
          'bad samples and stamps, gap, hole, restart, clock jump; with and without lateral)')
    print(f'  ISO 2631-1 of the run: {_iso_difference(info["baseline"]["iso"], new["iso"])}')


#: The largest relative difference of the ISO 2631-1 values two trees may give: their sums
#: are the same sums of the same squares, grouped differently at most (a few ulps).
ISO_REL = 1e-12


def _iso_difference(a: dict[str, Any], b: dict[str, Any]) -> str:
    """'identical', or the largest relative difference and its field; exits beyond ISO_REL."""
    if a == b:
        return 'identical'
    if a.keys() != b.keys() or any((a[k] is None) != (b[k] is None) for k in a):
        raise SystemExit(f'the two trees gave different ISO 2631-1 results: {a} / {b}')
    worst, where = 0.0, ''
    for k in a:
        for f in (a[k] or {}):
            x, y = a[k][f], b[k][f]
            rel = abs(x - y) / max(abs(x), abs(y), 1e-300)
            if not rel <= ISO_REL:
                raise SystemExit(f'ISO 2631-1 {k} {f}: {x!r} against {y!r} (beyond {ISO_REL})')
            if rel > worst:
                worst, where = rel, f'{k} {f}'
    return f'within {worst:.1e} relative (largest: {where})'


if __name__ == '__main__':
    main()
