"""Offline replay speed and memory: bag to per-segment report, fast path against rosbags.

A synthetic recording of ``--messages`` Imu messages at 640 Hz (default 1 M, 26 min) and
Odometry at 50 Hz is written with the real writer in both storages. The train laps the 1 km
Tehran line at 10 m/s (pose x wraps every 1000 m), so the report holds some 375 traverses.
In this one process it times, end to end (open the bag, read, decode, MonitorCore, report;
the monitor configuration is loaded once beforehand, as a fleet worker does):

* ``rosbags``: the per-message loop: rosbags' AnyReader deserializes every message (the
  baseline; ``--baseline-messages`` of them, default 300 k, scaled as a rate);
* ``fast``: the bulk path (MCAP chunks / sqlite3 blocks, compiled fixed-layout decoders),
  best of 3 runs;

then the traced peak memory of fast replays of a quarter and of the whole recording.
Results: messages per second, the ratio fast / rosbags, peak MB.
"""
from __future__ import annotations

import argparse
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

from trc_monitor.app.replay import ReplayResult, replay
from trc_monitor.monitor.config import build_config, make_store
from trc_monitor.storage.reader import open_bag
from trc_monitor.storage.writer import Recording, write_recording

T0 = 1_777_622_400_000_000_000
G = 9.80665


def recording(n: int) -> Recording:
    t = np.arange(n) / 640.0
    rng = np.random.default_rng(1)
    acc = rng.normal(0.0, 0.05, (n, 3))
    acc[:, 2] += G + 0.3 * np.sin(2 * np.pi * 1.3 * t)
    to = np.arange(int(t[-1] * 50) + 1) / 50.0
    return Recording(imu_stamp_ns=T0 + np.round(t * 1e9).astype(np.int64), accel_mps2=acc,
                     odom_stamp_ns=T0 + np.round(to * 1e9).astype(np.int64),
                     pose_x_m=(10.0 * to) % 1000.0, speed_mps=np.full(to.size, 10.0))


CFG = build_config({'line': 'tehran_line1', 'vehicle': 'tehran_metro', 'start_chainage_m': 0.0})


def run(bag: Path, decoder: str, repeat: int = 1) -> tuple[ReplayResult, float]:
    """Best of ``repeat`` runs from opening the bag to the finished report (config loaded)."""
    best = float('inf')
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = replay(open_bag(bag), CFG, make_store(CFG), imu_topic='/imu/data',
                     odom_topic='/odom', decoder=decoder)
        best = min(best, time.perf_counter() - t0)
    return res, best


def peak_mb(bag: Path) -> float:
    tracemalloc.start()
    run(bag, 'fast')
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / 1e6


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--messages', type=int, default=1_000_000)
    ap.add_argument('--baseline-messages', type=int, default=300_000)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix='trc-bench-') as tmp:
        d = Path(tmp)
        t0 = time.perf_counter()
        for storage in ('mcap', 'sqlite3'):
            write_recording(d / storage, recording(a.messages), storage=storage)
        write_recording(d / 'quarter', recording(a.messages // 4))
        write_recording(d / 'base', recording(a.baseline_messages))
        print(f'wrote the bags in {time.perf_counter() - t0:.0f} s; '
              f'MCAP {sum(f.stat().st_size for f in (d / "mcap").iterdir()) / 1e6:.0f} MB, '
              f'sqlite3 {sum(f.stat().st_size for f in (d / "sqlite3").iterdir()) / 1e6:.0f} MB')
        run(d / 'quarter', 'fast')                        # numba cache load, outside timing
        base, tb = run(d / 'base', 'rosbags')
        nb = base.report.messages['/imu/data']
        rate_b = nb / tb
        print(f'rosbags per-message loop (MCAP): {nb} Imu in {tb:.2f} s = {rate_b:,.0f} msg/s')
        results = {}
        for storage in ('mcap', 'sqlite3'):
            res, tf = run(d / storage, 'fast', repeat=3)
            n = res.report.messages['/imu/data']
            results[storage] = res
            print(f'fast ({storage}): {n} Imu in {tf:.2f} s = {n / tf:,.0f} msg/s = '
                  f'{n / tf / rate_b:.1f}x the rosbags loop; {len(res.segments)} traverses, '
                  f'{len(res.indices)} windows')
        same = [(s.traverse.segment_id, s.traverse.wz) for s in results['mcap'].segments] == [
            (s.traverse.segment_id, s.traverse.wz) for s in results['sqlite3'].segments]
        print(f'MCAP and sqlite3 reports identical: {same}')
        q, f = peak_mb(d / 'quarter'), peak_mb(d / 'mcap')
        print(f'traced peak memory of fast replay: {q:.1f} MB ({a.messages // 4} msg), '
              f'{f:.1f} MB ({a.messages} msg)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
