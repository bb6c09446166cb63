"""The monitor core's cost per odometry message, late in a long IMU silence against early in it.

The live node hands the core one odometry message at a time. When the IMU falls silent and the
odometry does not (a sensor unplugged on a moving train), the core keeps receiving fixes and no
sample to place. Before issue 18's last round the segment accumulator kept every such fix and
copied them all on each push, so a message cost more the longer the silence lasted.

Two cores (the node's defaults on the Tehran line) each get 10 s of 640 Hz IMU with 50 Hz
odometry; then one gets ``--silence`` s of odometry alone at ``--odom-hz`` (untimed), one
``push_odometry`` per message as the node calls it. Then both get ``--span`` s more of odometry
alone, message by message in turn, each message timed: the late core, ``--silence`` s into the
silence, against the fresh one, at its start, side by side so that a change of the machine's
speed hits both alike. The figure is the ratio of their median costs (1.0: the cost does not
grow), with the fixes the segment accumulator and the tracker hold at the end and the bound.

Run: ``./tools/bootstrap.sh && .venv/bin/python benchmarks/bench_core_silence.py`` (under a
minute; ``--silence 3600`` for an hour). ``PYTHONPATH=OTHER_TREE`` runs it on another checkout
of the project (one before the bound: no bound printed).
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

from trc_monitor.comfort import distance
from trc_monitor.monitor.config import build_config, make_store
from trc_monitor.monitor.core import MonitorCore


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--silence', type=float, default=1200.0,
                    help='seconds of odometry alone (default 1200: twice the fixes kept)')
    ap.add_argument('--odom-hz', type=float, default=50.0)
    ap.add_argument('--span', type=float, default=20.0, help='seconds timed at each end')
    args = ap.parse_args()
    if not (args.silence >= 2 * args.span > 0 and args.odom_hz > 0):
        ap.error(f'need --silence >= 2 --span > 0 and --odom-hz > 0: {vars(args)}')
    cfg = build_config({'line': 'tehran_line1', 'vehicle': 'tehran_metro'})
    t0 = 1_700_000_000 * 10**9
    speed = 10.0
    step = int(round(1e9 / args.odom_hz))

    def pose(t: int) -> float:
        return (t - t0) * 1e-9 * speed % 1000.0

    def started() -> MonitorCore:
        core = MonitorCore(cfg.settings, cfg.line, make_store(cfg))
        ti = t0 + np.arange(6400, dtype=np.int64) * 1_562_500
        acc = np.zeros((ti.size, 3))
        acc[:, 2] = 9.81 + 0.1 * np.sin(2 * np.pi * 1.5 * (ti - t0) * 1e-9)
        to = t0 + np.arange(0, int(10e9 / step)) * step
        core.push_odometry_many(to, speed_mps=np.full(to.size, speed),
                                pose_x_m=(to - t0) * 1e-9 * speed % 1000.0)
        core.push_imu(ti, acc)
        return core

    late, fresh = started(), started()
    t_late = t_fresh = t0 + int(10e9 / step) * step
    for _ in range(int(args.silence * args.odom_hz)):
        t_late += step
        late.push_odometry(t_late, speed_mps=speed, pose_x_m=pose(t_late))
    k = int(args.span * args.odom_hz)
    costs = np.empty((2, k))
    clock = time.perf_counter
    for i in range(k):
        t_late += step
        t_fresh += step
        a = clock()
        late.push_odometry(t_late, speed_mps=speed, pose_x_m=pose(t_late))
        b = clock()
        fresh.push_odometry(t_fresh, speed_mps=speed, pose_x_m=pose(t_fresh))
        costs[:, i] = b - a, clock() - b
    m_late, m_fresh = np.median(costs, axis=1).tolist()
    print(f'odometry at {args.odom_hz:g} Hz with the IMU silent (load {os.getloadavg()[0]:.2f}), '
          f'{k} messages each, in turn:')
    print(f'  median per message {args.silence:g} s into the silence {m_late * 1e6:.1f} us, '
          f'at its start {m_fresh * 1e6:.1f} us: late / fresh {m_late / m_fresh:.2f}')
    # a tree before the bound (PYTHONPATH=OTHER_TREE) has no MAX_FIX_AGE_S: no bound to print
    age = getattr(distance, 'MAX_FIX_AGE_S', None)
    bound = 'none' if age is None else str(int(age * args.odom_hz) + 2)
    print(f'  fixes held by the late core: segment accumulator {late._segacc._fix_t.size} '
          f'(bound {bound}), tracker {late._pos._t.size}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
