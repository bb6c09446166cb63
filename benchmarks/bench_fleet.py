"""Fleet pipeline throughput (1 and 2 workers) and the degradation rule's false alarms and power.

Throughput: a synthetic fleet (``--trains`` x ``--days`` recordings resampled from
``--base``, or the bags of ``--fleet``) goes through ``run_fleet`` into a fresh dataset. It
runs on a local Dask cluster of 1 worker, then of 2, both started (and warmed by one bag)
before the clock starts: a fleet job keeps its cluster. The figures are bags/s, Imu
messages/s (odometry not counted) and the ratio of 2 workers to 1. The pair runs ``--repeat``
times (default 3), 1 worker and 2 in turn (2 first in every other round), each run on a
cluster of its own, so that a change in the machine's speed during the benchmark (a shared
virtual machine's neighbours) falls on both; the summary gives the median and the best of
each and the median of the rounds' ratios.

In the same run, for the physical limits: the bags' bytes per Imu message, the page-cache read
bandwidth of their storage files and the sha256 bandwidth of one core over them (best of 3
each), and the driver's listing of the fleet (``bag_stamp``, what it does now) against hashing
it (what it did before issue 18).

Detection: ``--null`` fleets without degradation and ``--worn`` fleets with segment S07
degrading by ``--rate`` per day, each with its own noise seed. The output is the share of null
fleets with any flagged segment (the fleet-wide false-alarm rate; the rule holds it at
alpha = 0.05) and the share of worn fleets where S07 is flagged (the power).

The benchmark's process runs as a worker does: OpenBLAS on one thread (Dask's nanny sets
``OPENBLAS_NUM_THREADS=1`` for its workers; the process starts itself again with it when it is
not set) and, for the replay alone, the heap setting a worker's task gives its process
(``keep_heap_memory``).
"""
from __future__ import annotations

import argparse
import hashlib
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import psutil
from dask.distributed import Client
from timing import timed

from trc_monitor.app.cluster import local_cluster
from trc_monitor.app.fleet.pipeline import run_fleet
from trc_monitor.app.fleet.report import fleet_report
from trc_monitor.app.fleet.sources import bag_stamp, content_hash, expand_inputs
from trc_monitor.app.fleet.synth import FleetSpec, make_fleet
from trc_monitor.storage.reader import open_bag

ROOT = Path(__file__).resolve().parents[1]
IMU = 'sensor_msgs/msg/Imu'


def _cpu_s(pids: list[int]) -> float:
    """CPU seconds (user + system) used so far by the processes ``pids``."""
    return sum(sum(psutil.Process(p).cpu_times()[:2]) for p in pids)


def throughput(bags: list[Path], out: Path, workers: int, batch: int | None
               ) -> tuple[float, float, float]:
    """(wall s, the workers' CPU s, the driver's CPU s) of ``run_fleet`` over ``bags``.

    The cluster is the one ``trc fleet`` starts (:func:`local_cluster`). The driver's process
    holds the local scheduler too; a worker's CPU is its process's (the nanny that watches it
    is not counted, it idles).
    """
    with local_cluster(workers) as cluster:
        run_fleet(bags[:workers], out / 'warm', mapping=[], default_line=None,
                  scheduler=cluster.scheduler_address)          # imports and numba, per worker
        with Client(cluster) as client:
            pids = list(client.run(os.getpid).values())
        me = [os.getpid()]
        w0, d0, t0 = _cpu_s(pids), _cpu_s(me), time.perf_counter()
        s = run_fleet(bags, out / 'ds', mapping=[], default_line=None, batch=batch,
                      scheduler=cluster.scheduler_address)
        wall = time.perf_counter() - t0
        w1, d1 = _cpu_s(pids), _cpu_s(me)
        if s.done_now != len(bags):
            raise SystemExit(f'{s.done_now} of {len(bags)} bags done: {s.skipped[:3]}')
        return wall, w1 - w0, d1 - d0


def read_all(files: list[Path]) -> int:
    """Read the files into one reused buffer (as ``content_hash`` does, without hashing)."""
    buf = bytearray(1 << 20)
    n = 0
    for f in files:
        with open(f, 'rb', buffering=0) as fh:
            while k := fh.readinto(buf):
                n += k
    return n


def sha_all(files: list[Path]) -> int:
    """sha256 of the files' bytes, on one core, from the page cache."""
    buf = bytearray(1 << 20)
    view = memoryview(buf)
    n = 0
    for f in files:
        h = hashlib.sha256()
        with open(f, 'rb', buffering=0) as fh:
            while k := fh.readinto(buf):
                h.update(view[:k])
                n += k
    return n


def replay_alone(bags: list[Path]) -> float:
    """CPU seconds of ``replay_bag`` alone over ``bags`` in this process (after one warm bag).

    The baseline of the pipeline's own overhead: the same replays without hashing, rows,
    Parquet, Dask or the driver.
    """
    from trc_monitor.app.replay import keep_heap_memory, replay_bag
    keep_heap_memory()                     # as a fleet worker's task does
    replay_bag(bags[0])
    t0 = time.process_time()
    for b in bags:
        replay_bag(open_bag(b))
    return time.process_time() - t0


def limits(bags: list[Path]) -> tuple[int, int]:
    """Print the bytes per Imu message and the read and hash limits; (Imu messages, bytes)."""
    infos = [open_bag(b) for b in bags]
    files = [f for i in infos for f in i.files]
    imu = sum(t.count or 0 for i in infos for t in i.topics if t.msgtype == IMU)
    size = sum(f.stat().st_size for f in files)
    read_s, _ = timed(lambda: read_all(files), 3)
    sha_s, _ = timed(lambda: sha_all(files), 3)
    bpm = size / imu
    print(f'{len(bags)} bags, {imu:,} Imu messages, {size / 1e6:.1f} MB of storage files: '
          f'{bpm:.1f} B per Imu message (odometry included in the bytes)')
    print(f'page cache read: {size / read_s / 1e9:.2f} GB/s = {size / read_s / bpm / 1e6:.0f} M '
          f'Imu msg/s; sha256 on one core: {size / sha_s / 1e6:.0f} MB/s = '
          f'{size / sha_s / bpm / 1e6:.1f} M Imu msg/s')
    stamp_s, _ = timed(lambda: [bag_stamp(b) for b in bags], 3)
    hash_s, _ = timed(lambda: [content_hash(open_bag(b)) for b in bags], 3)
    print(f'driver: listing the fleet (bag_stamp) {stamp_s * 1e3:.1f} ms against hashing it '
          f'in the driver (before) {hash_s * 1e3:.1f} ms: {hash_s / stamp_s:.0f}x less')
    return imu, size


def main() -> int:
    if os.environ.get('OPENBLAS_NUM_THREADS') != '1':
        # as in a Dask worker; the imports above loaded numpy, so this process starts again
        env = dict(os.environ, OPENBLAS_NUM_THREADS='1')
        os.execve(sys.executable, [sys.executable, *sys.argv], env)
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--base', default=str(ROOT / 'bags' / 'tehran_line1_30kmh'))
    ap.add_argument('--trains', type=int, default=4)
    ap.add_argument('--days', type=int, default=8)
    ap.add_argument('--null', type=int, default=8)
    ap.add_argument('--worn', type=int, default=8)
    ap.add_argument('--rate', type=float, default=0.02)
    ap.add_argument('--fleet', default=None, metavar='DIR',
                    help='time the bags of this folder (e.g. from trc fleet-synth) instead')
    ap.add_argument('--repeat', type=int, default=3,
                    help='rounds of the 1- and 2-worker runs, in turn (default 3)')
    ap.add_argument('--batch', type=int, default=None,
                    help="bags per Dask task (default: run_fleet's, by the bags' sizes and "
                    "the cluster's worker threads)")
    a = ap.parse_args()
    if a.repeat < 1:
        ap.error(f'--repeat {a.repeat} must be >= 1')
    print(f'load average {os.getloadavg()[0]:.2f} at the start')
    with tempfile.TemporaryDirectory(prefix='trc-fleet-') as tmp:
        d = Path(tmp)
        t0 = time.perf_counter()
        if a.fleet:
            bags = expand_inputs([a.fleet])
        else:
            bags = make_fleet(a.base, d / 'fleet', FleetSpec(trains=a.trains, days=a.days))
            print(f'{len(bags)} bags from {Path(a.base).name} written in '
                  f'{time.perf_counter() - t0:.0f} s')
        imu, _ = limits(bags)
        alone = replay_alone(bags)
        print(f'replay alone, in this process: {alone / len(bags) * 1e3:.0f} ms CPU per bag, '
              f'{imu / alone:,.0f} Imu msg per CPU s')
        walls: dict[int, list[float]] = {1: [], 2: []}
        for k in range(a.repeat):
            for w in ((1, 2) if k % 2 == 0 else (2, 1)):     # a drift falls on both ways
                wall, wcpu, dcpu = throughput(bags, d / f'r{k}w{w}', w, a.batch)
                walls[w].append(wall)
                print(f'round {k + 1}, {w} worker(s): {len(bags)} bags in {wall:.2f} s = '
                      f'{len(bags) / wall:.2f} bags/s, {imu / wall:,.0f} Imu msg/s (load '
                      f'average {os.getloadavg()[0]:.2f}); CPU: workers {wcpu:.2f} s '
                      f'({wcpu / len(bags) * 1e3:.0f} ms/bag, {imu / wcpu:,.0f} Imu msg per '
                      f'CPU s, {alone / wcpu:.2f}x the replay alone), driver and scheduler '
                      f'{dcpu:.2f} s ({dcpu / len(bags) * 1e3:.1f} ms/bag)')
            print(f'round {k + 1}, 2 workers / 1 worker: {walls[1][-1] / walls[2][-1]:.2f}x')
        for w in (1, 2):
            rates = sorted(imu / t for t in walls[w])
            print(f'{w} worker(s) over {a.repeat} rounds: median {statistics.median(rates):,.0f}, '
                  f'best {rates[-1]:,.0f}, least {rates[0]:,.0f} Imu msg/s')
        ratios = [t1 / t2 for t1, t2 in zip(walls[1], walls[2])]
        print(f'2 workers / 1 worker: median of the rounds {statistics.median(ratios):.2f}x '
              f'(rounds {min(ratios):.2f}-{max(ratios):.2f}x)')
        base = str(ROOT / 'bags' / 'isfahan_line1_50kmh')
        alarms = hits = 0
        for k in range(a.null + a.worn):
            worn = k >= a.null
            spec = FleetSpec(trains=3, days=5, degrade={'S07': a.rate} if worn else {},
                             seed=100 + k)
            fb = make_fleet(base, d / f'f{k}', spec)
            run_fleet(fb, d / f'f{k}_ds', mapping=[], default_line=None, workers=2)
            flagged = fleet_report(d / f'f{k}_ds', d / f'f{k}.html')['isfahan_line1'][
                'flagged']
            if worn:
                hits += 'S07' in flagged
            else:
                alarms += bool(flagged)
        print(f'false alarms: {alarms}/{a.null} null fleets flagged a segment; detection: '
              f'{hits}/{a.worn} worn fleets flagged S07 (rate {a.rate:g}/day of '
              'acceleration, 3 trains x 5 days)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
