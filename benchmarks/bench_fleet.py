"""Fleet pipeline throughput (1 and 2 workers) and the degradation rule's false alarms and power.

Throughput: a synthetic fleet (``--trains`` x ``--days`` recordings resampled from
``--base``) goes through ``run_fleet`` into a fresh dataset. It runs on a local Dask cluster
of 1 worker, then of 2, both started before the clock starts: a fleet job keeps its cluster.
The figures are bags/s, Imu messages/s and the ratio of 2 workers to 1.

Detection: ``--null`` fleets without degradation and ``--worn`` fleets with segment S07
degrading by ``--rate`` per day, each with its own noise seed. The output is the share of null
fleets with any flagged segment (the fleet-wide false-alarm rate; the rule holds it at
alpha = 0.05) and the share of worn fleets where S07 is flagged (the power).
"""
from __future__ import annotations

import argparse
import logging
import tempfile
import time
from pathlib import Path

from dask.distributed import LocalCluster

from trc_monitor.app.fleet.pipeline import run_fleet
from trc_monitor.app.fleet.report import fleet_report
from trc_monitor.app.fleet.synth import FleetSpec, make_fleet

ROOT = Path(__file__).resolve().parents[1]


def throughput(bags: list[Path], out: Path, workers: int) -> tuple[float, int]:
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=':0', silence_logs=logging.CRITICAL) as cluster:
        run_fleet(bags[:1], out / 'warm', mapping=[], default_line=None,
                  scheduler=cluster.scheduler_address)          # imports and numba, per worker
        t0 = time.perf_counter()
        s = run_fleet(bags, out / 'ds', mapping=[], default_line=None,
                      scheduler=cluster.scheduler_address)
        return time.perf_counter() - t0, s.messages


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--base', default=str(ROOT / 'bags' / 'tehran_line1_30kmh'))
    ap.add_argument('--trains', type=int, default=4)
    ap.add_argument('--days', type=int, default=8)
    ap.add_argument('--null', type=int, default=8)
    ap.add_argument('--worn', type=int, default=8)
    ap.add_argument('--rate', type=float, default=0.02)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix='trc-fleet-') as tmp:
        d = Path(tmp)
        t0 = time.perf_counter()
        bags = make_fleet(a.base, d / 'fleet', FleetSpec(trains=a.trains, days=a.days))
        print(f'{len(bags)} bags from {Path(a.base).name} written in '
              f'{time.perf_counter() - t0:.0f} s')
        rates = {}
        for w in (1, 2):
            wall, msgs = throughput(bags, d / f'w{w}', w)
            rates[w] = len(bags) / wall
            print(f'{w} worker(s): {len(bags)} bags in {wall:.2f} s = {rates[w]:.2f} bags/s, '
                  f'{msgs / wall:,.0f} msg/s')
        print(f'2 workers / 1 worker: {rates[2] / rates[1]:.2f}x')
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
