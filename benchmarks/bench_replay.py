"""Offline replay speed and memory: bag to per-segment report, against two rosbags baselines.

A synthetic recording of ``--messages`` Imu messages at 640 Hz (default 1.2 M, 31 min) and
Odometry at 50 Hz. The train laps the 1 km Tehran line at 10 m/s (pose x wraps every 1000 m).
It is written five times:

* by this project's writer (``trc_monitor.storage.writer``): MCAP (zstd chunks) and sqlite3;
* by rosbags' own ``Writer``, as a user's bag would be: MCAP with uncompressed chunks, MCAP with
  zstd chunks (``CompressionMode.STORAGE``) and sqlite3. The messages are serialized once by the
  rosbags typestore and their stamp and values patched in place (checked against rosbags'
  deserializer below).

Per bag it measures, all in this one run:

* ``plain loop``: the loop a user writes first: ``AnyReader``, ``deserialize`` every Imu
  message, read ``linear_acceleration`` into an array (``--baseline-messages`` of them, as a
  rate). The second baseline of issue 18.
* ``in process``: ``replay`` from opening the bag to the finished report (the configuration
  loaded once, as a fleet worker does), best of ``--repeat``;
* ``process``: ``trc replay BAG`` run as a subprocess, wall time from start to exit (imports
  and start-up included), best of ``--repeat``; ``python -c pass`` is timed alongside. It reads
  the bag in a child process on the second core (``--read-ahead``, the default where there are
  two cores); ``one process`` is the same command with ``--no-read-ahead``, run in turn with it;
* ``page cache``: the bag's files read back into one buffer (they are in the page cache after
  the runs): bytes per message and the read bandwidth, the rate at which reading alone would
  limit a replay.

The critical path of a process that reads ahead: the start-up of a process that imports the
replay modules, plus the core alone over the slices of the rosbags MCAP bag read beforehand.
The fixed part of a ``trc replay`` process and its rate beyond it: the project's MCAP zstd
recording at a quarter and at the full length as processes, in turn, best of ``--repeat``;
the rate is the difference of messages over the difference of times.
Then the per-message rosbags decoder of ``replay`` (``--decoder rosbags``, the first baseline),
the traced peak memory of fast replays of a quarter and of the whole recording, and the largest
resident set of a ``trc replay`` process or its reading child for the same two bags.
``--quick`` runs 200 k messages, 50 k for the baselines, one repeat (a minute or so).

``--against TREE`` also times ``trc replay`` of every bag from another checkout of the project
(for instance the tree before a change: ``git worktree add --detach /tmp/before main``), run
with this venv and ``PYTHONPATH=TREE``, interleaved with this tree's runs, best of
``--repeat``: wall and CPU time of both, their ratios, and whether the two printed reports are
identical.
"""
from __future__ import annotations

import argparse
import os
import resource
import struct
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path
from typing import Any

import numpy as np

from trc_monitor.app.replay import SLICE_S, ReplayResult, replay, slices
from trc_monitor.monitor.config import build_config, make_store
from trc_monitor.monitor.core import MonitorCore
from trc_monitor.storage.reader import open_bag, read_streams
from trc_monitor.storage.records import IMU_TYPE, ODOM_TYPE, ReadReport
from trc_monitor.storage.writer import Recording, write_recording

T0 = 1_777_622_400_000_000_000
G = 9.80665
LINE, VEHICLE = 'tehran_line1', 'tehran_metro'


def recording(n: int) -> Recording:
    t = np.arange(n) / 640.0
    rng = np.random.default_rng(1)
    acc = rng.normal(0.0, 0.05, (n, 3))
    acc[:, 2] += G + 0.3 * np.sin(2 * np.pi * 1.3 * t)
    to = np.arange(int(t[-1] * 50) + 1) / 50.0
    return Recording(imu_stamp_ns=T0 + np.round(t * 1e9).astype(np.int64), accel_mps2=acc,
                     odom_stamp_ns=T0 + np.round(to * 1e9).astype(np.int64),
                     pose_x_m=(10.0 * to) % 1000.0, speed_mps=np.full(to.size, 10.0))


CFG = build_config({'line': LINE, 'vehicle': VEHICLE, 'start_chainage_m': 0.0})


def _template(ts: Any, typ: str, msg: Any, marks: tuple[float, ...]) -> tuple[bytes, list[int]]:
    """One serialized message and the byte offsets of the doubles that hold ``marks``."""
    raw = bytes(ts.serialize_cdr(msg, typ))
    offs = [raw.find(struct.pack('<d', m)) for m in marks]
    if min(offs) < 0 or len(set(offs)) != len(offs):
        raise RuntimeError(f'{typ}: template marks not found once each')
    return raw, offs


def _rows(template: bytes, stamp_ns: np.ndarray, offs: list[int],
          values: list[np.ndarray]) -> np.ndarray:
    """``len(stamp_ns)`` copies of a CDR template with the stamp and the doubles patched."""
    n = stamp_ns.size
    rows = np.tile(np.frombuffer(template, np.uint8), (n, 1))
    rows[:, 4:8] = (stamp_ns // 1_000_000_000).astype('<i4').view(np.uint8).reshape(n, 4)
    rows[:, 8:12] = (stamp_ns % 1_000_000_000).astype('<u4').view(np.uint8).reshape(n, 4)
    for off, v in zip(offs, values):
        rows[:, off:off + 8] = np.ascontiguousarray(v, '<f8').view(np.uint8).reshape(n, 8)
    return rows


def rosbags_bag(out: Path, rec: Recording, storage: str, zstd: bool = False) -> Path:
    """``rec`` written by rosbags' own Writer (Kilted typestore, rosbag2 version 9)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_KILTED)
    t = ts.types
    hdr = t['std_msgs/msg/Header'](stamp=t['builtin_interfaces/msg/Time'](sec=1, nanosec=2),
                                   frame_id='imu_link')
    vec, quat = t['geometry_msgs/msg/Vector3'], t['geometry_msgs/msg/Quaternion']
    ident, zero = quat(x=0.0, y=0.0, z=0.0, w=1.0), vec(x=0.0, y=0.0, z=0.0)
    m9 = np.r_[-1.0, np.zeros(8)]
    imu, ioff = _template(ts, IMU_TYPE, t[IMU_TYPE](
        header=hdr, orientation=ident, orientation_covariance=m9, angular_velocity=zero,
        angular_velocity_covariance=m9, linear_acceleration=vec(x=11.5, y=12.5, z=13.5),
        linear_acceleration_covariance=np.diag([1e-4] * 3).ravel()), (11.5, 12.5, 13.5))
    ohdr = t['std_msgs/msg/Header'](stamp=hdr.stamp, frame_id='odom')
    odom, ooff = _template(ts, ODOM_TYPE, t[ODOM_TYPE](
        header=ohdr, child_frame_id='base_link',
        pose=t['geometry_msgs/msg/PoseWithCovariance'](pose=t['geometry_msgs/msg/Pose'](
            position=t['geometry_msgs/msg/Point'](x=21.5, y=0.0, z=0.0), orientation=ident),
            covariance=np.zeros(36)),
        twist=t['geometry_msgs/msg/TwistWithCovariance'](twist=t['geometry_msgs/msg/Twist'](
            linear=vec(x=22.5, y=0.0, z=0.0), angular=zero), covariance=np.zeros(36))),
        (21.5, 22.5))
    irows = _rows(imu, rec.imu_stamp_ns, ioff, [rec.accel_mps2[:, k] for k in range(3)])
    orows = _rows(odom, rec.odom_stamp_ns, ooff, [rec.pose_x_m, rec.speed_mps])
    check = ts.deserialize_cdr(irows[-1].tobytes(), IMU_TYPE)
    want = rec.accel_mps2[-1]
    got = check.linear_acceleration
    if (got.x, got.y, got.z) != tuple(want) or check.header.stamp.nanosec != int(
            rec.imu_stamp_ns[-1] % 1_000_000_000):
        raise RuntimeError('patched Imu template does not deserialize to its values')
    stamps = np.concatenate([rec.imu_stamp_ns, rec.odom_stamp_ns])
    order = np.argsort(stamps, kind='stable').tolist()
    n_imu = rec.imu_stamp_ns.size
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    writer = Writer(out, version=9, storage_plugin=plugin)
    if zstd:
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with writer:
        ci = writer.add_connection('/imu/data', IMU_TYPE, typestore=ts)
        co = writer.add_connection('/odom', ODOM_TYPE, typestore=ts)
        ib, ob = irows.tobytes(), orows.tobytes()
        il, ol = irows.shape[1], orows.shape[1]
        st = stamps.tolist()
        for j in order:
            if j < n_imu:
                writer.write(ci, st[j], ib[j * il:(j + 1) * il])
            else:
                i = j - n_imu
                writer.write(co, st[j], ob[i * ol:(i + 1) * ol])
    return out


def plain_loop(bag: Path, limit: int) -> float:
    """Imu msg/s of the plain rosbags loop (AnyReader, deserialize, linear_acceleration)."""
    from rosbags.highlevel import AnyReader
    t0 = time.perf_counter()
    acc = np.empty((limit, 3))
    n = 0
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == '/imu/data']
        for conn, _, raw in reader.messages(connections=conns):
            a = reader.deserialize(raw, conn.msgtype).linear_acceleration
            acc[n] = (a.x, a.y, a.z)
            n += 1
            if n == limit:
                break
    return n / (time.perf_counter() - t0)


def run(bag: Path, decoder: str, repeat: int = 1) -> tuple[ReplayResult, float]:
    """Best of ``repeat`` runs from opening the bag to the finished report (config loaded)."""
    best = float('inf')
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = replay(open_bag(bag), CFG, make_store(CFG), imu_topic='/imu/data',
                     odom_topic='/odom', decoder=decoder)
        best = min(best, time.perf_counter() - t0)
    return res, best


def trc_command() -> list[str]:
    script = Path(sys.executable).with_name('trc')
    return [str(script)] if script.exists() else [sys.executable, '-m', 'trc_monitor.cli']


def process_s(argv: list[str], repeat: int) -> float:
    """Best wall time of ``argv`` as a process, from start to exit."""
    return process_times(argv, repeat)[0]


def process_times(argv: list[str], repeat: int) -> tuple[float, float]:
    """Best wall time and best CPU time (user + system) of ``argv`` as a process.

    The CPU time is the process's own (its rusage), so it is less disturbed than the wall time
    by other work on a shared machine.
    """
    best, best_cpu = float('inf'), float('inf')
    for _ in range(repeat):
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(argv, check=True, stdout=subprocess.DEVNULL)
        best = min(best, time.perf_counter() - t0)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        best_cpu = min(best_cpu, r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
    return best, best_cpu


def max_rss_mb(argv: list[str]) -> float:
    """The largest resident set (MB) of ``argv`` or any process it started, run once."""
    code = ('import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True, '
            'stdout=subprocess.DEVNULL); '
            'print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)')
    out = subprocess.run([sys.executable, '-c', code, *argv], check=True, capture_output=True,
                         text=True).stdout
    return int(out.split()[-1]) / 1024            # ru_maxrss is in KiB on Linux


def process_ab(args: list[str], before: Path, repeat: int
               ) -> tuple[tuple[float, float], tuple[float, float], bool]:
    """(best wall, best CPU) of ``python -m trc_monitor.cli ARGS`` from this tree and from
    ``before``, run in turn with the same interpreter, and whether their outputs agree."""
    trees = {'now': str(Path(__file__).resolve().parents[1]), 'before': str(before)}
    best = {k: [float('inf'), float('inf')] for k in trees}
    outs: dict[str, set[bytes]] = {k: set() for k in trees}
    for name, tree in trees.items():     # ``-m`` puts the working folder first on sys.path:
        where = subprocess.run(               # each tree runs from its own, checked here
            [sys.executable, '-c', 'import trc_monitor; print(trc_monitor.__file__)'],
            env=dict(os.environ, PYTHONPATH=tree), cwd=tree, check=True,
            capture_output=True, text=True).stdout.strip()
        if not Path(where).resolve().is_relative_to(Path(tree).resolve()):
            raise RuntimeError(f'{name} tree {tree}: trc_monitor imported from {where}')
    for _ in range(repeat):
        for name, tree in trees.items():
            env = dict(os.environ, PYTHONPATH=tree)
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            out = subprocess.run([sys.executable, '-m', 'trc_monitor.cli', *args], env=env,
                                 cwd=tree, check=True, capture_output=True).stdout
            wall = time.perf_counter() - t0
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu = r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime
            best[name] = [min(best[name][0], wall), min(best[name][1], cpu)]
            outs[name].add(out)
    same = len(outs['now']) == 1 and outs['now'] == outs['before']
    return (best['now'][0], best['now'][1]), (best['before'][0], best['before'][1]), same


def core_alone_s(bag: Path, repeat: int) -> float:
    """Best time of the monitor core alone over the bag's slices, read beforehand.

    With reading in a child process, this plus a process's start-up is the critical path.
    """
    data = list(slices(read_streams(open_bag(bag), '/imu/data', '/odom', report=ReadReport()),
                       int(SLICE_S * 1e9)))
    best = float('inf')
    for _ in range(repeat):
        t0 = time.perf_counter()
        core = MonitorCore(CFG.settings, CFG.line, make_store(CFG))
        for imu, odom in data:
            core.push_odometry_many(odom.stamp_ns, speed_mps=odom.speed_mps,
                                    pose_x_m=odom.pose_x_m)
            core.push_imu(imu.stamp_ns, imu.accel_mps2)
        core.finish()
        best = min(best, time.perf_counter() - t0)
    return best


def read_back(bag: Path) -> tuple[int, float]:
    """Bytes of the bag's files and the best of 3 read rates (B/s) from the page cache."""
    files = [f for f in bag.iterdir() if f.suffix in ('.mcap', '.db3')]
    size = sum(f.stat().st_size for f in files)
    buf = bytearray(16 << 20)
    best = float('inf')
    for _ in range(3):
        t0 = time.perf_counter()
        for f in files:
            with open(f, 'rb', buffering=0) as fh:
                while fh.readinto(buf):
                    pass
        best = min(best, time.perf_counter() - t0)
    return size, size / best


def peak_mb(bag: Path) -> float:
    tracemalloc.start()
    run(bag, 'fast')
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / 1e6


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--messages', type=int, default=1_200_000)
    ap.add_argument('--baseline-messages', type=int, default=300_000)
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--quick', action='store_true',
                    help='200 k messages, 50 k for the baselines, one repeat')
    ap.add_argument('--against', metavar='TREE', type=Path,
                    help='another checkout whose trc replay is timed against this one')
    a = ap.parse_args()
    if a.against and not (a.against / 'trc_monitor' / 'cli' / '__init__.py').is_file():
        ap.error(f'--against {a.against}: not a checkout of trc_monitor')
    if a.quick:
        a.messages, a.baseline_messages, a.repeat = 200_000, 50_000, 1
    with tempfile.TemporaryDirectory(prefix='trc-bench-') as tmp:
        d = Path(tmp)
        t0 = time.perf_counter()
        rec = recording(a.messages)
        bags = {'project MCAP zstd': write_recording(d / 'p-mcap', rec, storage='mcap'),
                'project sqlite3': write_recording(d / 'p-sqlite3', rec, storage='sqlite3'),
                'rosbags MCAP': rosbags_bag(d / 'r-mcap', rec, 'mcap'),
                'rosbags MCAP zstd': rosbags_bag(d / 'r-mcap-zstd', rec, 'mcap', zstd=True),
                'rosbags sqlite3': rosbags_bag(d / 'r-sqlite3', rec, 'sqlite3')}
        write_recording(d / 'quarter', recording(a.messages // 4))
        write_recording(d / 'base', recording(a.baseline_messages))
        print(f'{a.messages} Imu + {rec.odom_stamp_ns.size} Odometry messages; wrote 5 bags in '
              f'{time.perf_counter() - t0:.0f} s')
        run(d / 'quarter', 'fast')                        # filter plans built, outside timing
        cmd = trc_command()
        t_pass = process_s([sys.executable, '-c', 'pass'], a.repeat)
        t_help = process_s(cmd + ['--help'], a.repeat)
        print(f'python -c pass {t_pass:.3f} s; trc --help {t_help:.3f} s as processes')
        env_n = os.cpu_count()
        print(f'{env_n} cores; load average {os.getloadavg()[0]:.1f} at start')
        results = {}
        print('| bag | MB | B/msg | plain loop msg/s | in process msg/s | process s | '
              'process msg/s | process / plain loop | process CPU s | one process s | '
              'one process msg/s | page-cache GB/s | read-limit msg/s |')
        print('| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |')
        for name, bag in bags.items():
            plain = plain_loop(bag, min(a.baseline_messages, a.messages))
            res, tf = run(bag, 'fast', repeat=a.repeat)
            n = res.report.messages['/imu/data']
            results[name] = res
            argv = cmd + ['replay', str(bag), '--line', LINE, '--vehicle', VEHICLE]
            tp = t1 = cpu = float('inf')
            for _ in range(a.repeat):                 # the two ways in turn, best of each
                w, c = process_times(argv, 1)
                tp, cpu = min(tp, w), min(cpu, c)
                t1 = min(t1, process_s(argv + ['--no-read-ahead'], 1))
            size, bw = read_back(bag)
            per_msg = size / (n + rec.odom_stamp_ns.size)
            print(f'| {name} | {size / 1e6:.0f} | {per_msg:.0f} | {plain:,.0f} | '
                  f'{n / tf:,.0f} | {tp:.2f} | {n / tp:,.0f} | {n / tp / plain:.1f}x | '
                  f'{cpu:.2f} | {t1:.2f} | {n / t1:,.0f} | {bw / 1e9:.1f} | '
                  f'{n * bw / size:,.0f} |', flush=True)
        t_import = process_s([sys.executable, '-c', 'import trc_monitor.cli.replay'], a.repeat)
        t_core = core_alone_s(bags['rosbags MCAP'], a.repeat)
        n_all = results['rosbags MCAP'].report.messages['/imu/data']
        print(f'critical path of a process reading ahead: start-up (Python and the replay '
              f'modules) {t_import:.2f} s + the core alone {t_core:.2f} s = '
              f'{t_import + t_core:.2f} s, {n_all / (t_import + t_core):,.0f} msg/s')
        nq, nf = a.messages // 4, results['project MCAP zstd'].report.messages['/imu/data']
        tq = tf = float('inf')
        for _ in range(a.repeat):                     # the two sizes in turn, best of each
            for bag in (d / 'quarter', bags['project MCAP zstd']):
                w = process_s(cmd + ['replay', str(bag), '--line', LINE, '--vehicle', VEHICLE], 1)
                if bag == d / 'quarter':
                    tq = min(tq, w)
                else:
                    tf = min(tf, w)
        if tf > tq:
            rate = (nf - nq) / (tf - tq)
            print(f'trc replay of the project MCAP zstd recording at {nq:,} and {nf:,} Imu '
                  f'messages: {tq:.2f} and {tf:.2f} s, so a fixed part of '
                  f'{tq - nq / rate:.2f} s and {rate:,.0f} msg/s beyond it')
        else:
            print(f'trc replay at {nq:,} and {nf:,} Imu messages: {tq:.2f} and {tf:.2f} s, '
                  'the difference below what this machine resolves')
        ref = [(s.traverse.segment_id, s.traverse.wz) for s in
               results['project MCAP zstd'].segments]
        same = all([(s.traverse.segment_id, s.traverse.wz) for s in r.segments] == ref
                   for r in results.values())
        print(f'{len(ref)} traverses; the five reports identical: {same}')
        if a.against:
            print(f'\n`trc replay` from this tree and from {a.against} (same venv, '
                  f'interleaved, best of {a.repeat}):\n')
            print('| bag | before s | now s | wall ratio | before CPU s | now CPU s | '
                  'CPU ratio | now M msg/s | reports identical |')
            print('| --- | --- | --- | --- | --- | --- | --- | --- | --- |')
            for name, bag in bags.items():
                n = results[name].report.messages['/imu/data']
                (tn, cn), (tb, cb), ident = process_ab(
                    ['replay', str(bag), '--line', LINE, '--vehicle', VEHICLE], a.against,
                    a.repeat)
                print(f'| {name} | {tb:.2f} | {tn:.2f} | {tb / tn:.2f}x | {cb:.2f} | {cn:.2f} '
                      f'| {cb / cn:.2f}x | {n / tn / 1e6:.2f} | {ident} |', flush=True)
            print(f'load average {os.getloadavg()[0]:.1f} after the comparison')
        base, tb = run(d / 'base', 'rosbags')
        nb = base.report.messages['/imu/data']
        print(f'replay --decoder rosbags (project MCAP): {nb} Imu in {tb:.2f} s = '
              f'{nb / tb:,.0f} msg/s')
        q, f = peak_mb(d / 'quarter'), peak_mb(bags['project MCAP zstd'])
        print(f'traced peak memory of fast replay: {q:.1f} MB ({a.messages // 4} msg), '
              f'{f:.1f} MB ({a.messages} msg)')
        rss = [max_rss_mb(cmd + ['replay', str(b), '--line', LINE, '--vehicle', VEHICLE])
               for b in (d / 'quarter', bags['project MCAP zstd'])]
        print(f'largest resident set of trc replay or its reading child: {rss[0]:.0f} MB '
              f'({a.messages // 4} msg), {rss[1]:.0f} MB ({a.messages} msg)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
