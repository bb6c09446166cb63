"""RSS of the comfort_monitor PROCESS over a long live feed, against a bare subscriber.

Run: ./tools/bootstrap.sh && .venv/bin/python benchmarks/bench_node_memory.py [--minutes 30]

One run starts, on real DDS (localhost):

* a **feed** process publishing 640 Hz Imu and 50 Hz Odometry at their pace: a train shuttling
  at up to 15 m/s over the first 400 m of the line, stopping at both ends (segments keep being
  entered and left at every speed);
* ``comfort_monitor`` with the shipped parameters (config/comfort_monitor.yaml), in the namespace
  /bench_memory (its input topics too), so tests on the same ROS_DOMAIN_ID do not cross it;
* a listener of every output of the node (a recorder or dashboard would be there);
* a **bare subscriber** of the same two topics that does nothing (the baseline: rclpy and DDS
  alone), fed by the same publisher at the same time.

Before that, the cause is shown on the monitor core alone (no DDS), fed the same shuttle as fast
as it runs for ``--core-minutes`` simulated minutes: once with the entry-count caches the
spectral engine had before, once with the byte-bounded caches of now.

The RSS of both processes is sampled every ``--every`` seconds; the slope after the warm-up
(the first ``--warmup`` minutes) is fitted by least squares and printed in MB per hour for each,
with the difference (what the node itself adds). The goal is < 5 MB/h for the node.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))
os.environ.setdefault('ROS_LOG_DIR', tempfile.mkdtemp(prefix='trc-bench-log-'))


def rss_mb(pid: int) -> float:
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) / 1024
    return float('nan')


NS = '/bench_memory'       # a namespace of its own: tests on the same domain do not cross it
IMU_TOPIC, ODOM_TOPIC = f'{NS}/imu/data', f'{NS}/odom'


def role_bare() -> int:
    import rclpy
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Imu

    from trc_monitor.ros.comfort_monitor import SENSOR_QOS
    from trc_monitor.ros.spinning import init, make_executor, spin_until_stopped
    stop = init(sys.argv)
    node = rclpy.create_node('bare_subscriber', namespace=NS)
    node.create_subscription(Imu, IMU_TOPIC, lambda m: None, SENSOR_QOS)
    node.create_subscription(Odometry, ODOM_TOPIC, lambda m: None, SENSOR_QOS)
    ex = make_executor('single')
    ex.add_node(node)
    spin_until_stopped(ex, stop)
    return 0


def role_listen(log: str) -> int:
    """What a deployment has: a subscriber of every output of the node. It counts the
    ComfortIndex messages (written to ``log`` at the end: the node did work)."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from trc_monitor_msgs.msg import ComfortAlert, ComfortIndex, SegmentComfort

    from trc_monitor.ros.comfort_monitor import LATCHED_QOS, RELIABLE_QOS
    from trc_monitor.ros.spinning import init, make_executor, spin_until_stopped
    stop = init(sys.argv)
    node = rclpy.create_node('bench_memory_listener', namespace=NS)
    count = {'index': 0, 'valid': 0}

    def on_index(m: ComfortIndex) -> None:
        count['index'] += 1
        count['valid'] += int(m.valid_vertical)

    node.create_subscription(ComfortIndex, 'trc/comfort_index', on_index, RELIABLE_QOS)
    node.create_subscription(SegmentComfort, 'trc/segment_comfort', lambda m: None,
                             RELIABLE_QOS)
    node.create_subscription(ComfortAlert, 'trc/alerts', lambda m: None, LATCHED_QOS)
    node.create_subscription(DiagnosticArray, '/diagnostics', lambda m: None, 10)
    ex = make_executor('single')
    ex.add_node(node)
    spin_until_stopped(ex, stop)
    Path(log).write_text(json.dumps(count))
    return 0


def role_feed(seconds: float) -> int:
    """640 Hz Imu, 50 Hz Odometry; x shuttles over [0, 400] m, 0 to 15 m/s and back.

    x = 200 (1 - cos(w t)) with w = 15/200 rad/s: the speed 200 w sin(w t) runs from 0 to
    15 m/s and back each way, as a shuttle that stops at both ends; plus odometry noise.
    """
    import rclpy
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Imu

    from trc_monitor.ros.convert import to_time
    from trc_monitor.ros.spinning import init
    stop = init(sys.argv)
    node = rclpy.create_node('bench_memory_feed', namespace=NS)
    ip = node.create_publisher(Imu, IMU_TOPIC, 100)
    op = node.create_publisher(Odometry, ODOM_TOPIC, 100)
    deadline = time.monotonic() + 30
    while ip.get_subscription_count() < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    rate, w = 640, 15.0 / 200.0
    t0 = 1_700_000_000_000_000_000
    imu, odom = Imu(), Odometry()
    imu.header.frame_id = 'carbody_imu'
    rng = np.random.default_rng(0)
    noise = np.random.default_rng(1)
    start = time.monotonic()
    i = 0
    z = 9.80665 + 0.3 * rng.standard_normal(rate)
    y = 0.1 * rng.standard_normal(rate)
    while not stop.is_set() and i < seconds * rate:
        due = start + i / rate
        d = due - time.monotonic()
        if d > 0:
            time.sleep(d)
        stamp = t0 + i * 1_562_500
        if i == 0 or (i * 50) // rate != ((i - 1) * 50) // rate:    # 50 Hz
            ts = i / rate
            odom.header.stamp = to_time(stamp)
            # odometry noise (5 cm, 5 cm/s): traverse lengths differ as on a real train
            odom.twist.twist.linear.x = (200.0 * w * math.sin(w * ts)
                                         + 0.05 * noise.standard_normal())
            odom.pose.pose.position.x = (200.0 * (1.0 - math.cos(w * ts))
                                         + 0.05 * noise.standard_normal())
            op.publish(odom)
        imu.header.stamp = to_time(stamp)
        imu.linear_acceleration.y = float(y[i % rate])
        imu.linear_acceleration.z = float(z[i % rate])
        ip.publish(imu)
        i += 1
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def role_core(variant: str, minutes: float) -> int:
    """The monitor core alone on the same shuttle (noisy odometry), simulated as fast as it runs;
    ``variant`` 'count' puts back the entry-count caches the spectral engine had before (128,
    128 and 32 entries, functools.lru_cache), 'bytes' keeps the byte-bounded ones. Prints
    the RSS every simulated 2 minutes as JSON."""
    import functools

    import trc_monitor.comfort.spectral as sp
    if variant == 'count':
        for name, size in (('power_weights', 128), ('_interleaved_weights', 128),
                           ('_ramp', 32)):
            setattr(sp, name, functools.lru_cache(maxsize=size)(getattr(sp, name).__wrapped__))
    from trc_monitor.catalog.lines import get_line
    from trc_monitor.catalog.vehicles import get_vehicle
    from trc_monitor.comfort.resample import GridSettings
    from trc_monitor.comfort.rolling import WindowSettings
    from trc_monitor.monitor.core import MonitorCore, MonitorSettings
    from trc_monitor.monitor.position import PositionSettings
    from trc_monitor.monitor.predictions import PredictionStore
    line = get_line('isfahan_line1')
    store = PredictionStore(line)
    store.use_paper_model(get_vehicle('isfahan_metro'))
    core = MonitorCore(MonitorSettings(window=WindowSettings(grid=GridSettings(fs_hz=640.0,
                                                                               reorder_s=0.005)
                                                             ),
                                       position=PositionSettings(start_chainage_m=line.start_m)),
                       line, store)
    rng, noise = np.random.default_rng(0), np.random.default_rng(1)
    fs, t0, w = 640, 1_000_000_000, 15.0 / 200.0
    out = {}
    for sec in range(int(minutes * 60)):
        t = t0 + np.arange(sec * fs, (sec + 1) * fs) * 1_562_500
        acc = np.c_[np.zeros(fs), 0.1 * rng.standard_normal(fs),
                    9.80665 + 0.3 * rng.standard_normal(fs)]
        for j in range(0, fs, 32):
            core.push_imu(t[j:j + 32], acc[j:j + 32])
        for j in range(50):
            ts = sec + j / 50
            v = 200 * w * math.sin(w * ts) + 0.05 * noise.standard_normal()
            x = 200 * (1 - math.cos(w * ts)) + 0.05 * noise.standard_normal()
            core.push_odometry(t0 + sec * 1_000_000_000 + j * 20_000_000, speed_mps=v,
                               pose_x_m=x)
        if (sec + 1) % 120 == 0:
            out[str(sec + 1)] = rss_mb(os.getpid())
    print(json.dumps(out))
    return 0


def core_check(minutes: float) -> None:
    """The cause, shown on the core: entry-count caches against byte-bounded ones."""
    res = {}
    for variant in ('count', 'bytes'):
        run = subprocess.run([sys.executable, __file__, '--role', 'core', variant, str(minutes)],
                             capture_output=True, text=True, check=True)
        res[variant] = json.loads(run.stdout)
    print(f'Monitor core alone, the same shuttle simulated for {minutes:g} min (RSS, MB):')
    for variant, what in (('count', 'entry-count caches (before)'),
                          ('bytes', 'byte-bounded caches (now) ')):
        r = res[variant]
        keys = sorted(r, key=int)
        print(f'  {what}: ' + ' '.join(f'{r[k]:.1f}' for k in keys)
              + f'  (growth {r[keys[-1]] - r[keys[0]]:+.1f} MB after the first 2 min)')


def slope_mb_per_h(t_s: np.ndarray, mb: np.ndarray) -> float:
    """Least-squares slope of RSS against time, in MB/h."""
    return float(np.polyfit(t_s / 3600.0, mb, 1)[0])


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument('--role', nargs='+')
    ap.add_argument('--minutes', type=float, default=30.0, help='measured run (default 30)')
    ap.add_argument('--warmup', type=float, default=3.0, help='minutes left out of the fit')
    ap.add_argument('--every', type=float, default=10.0, help='seconds between RSS samples')
    ap.add_argument('--json', help='also write the samples to this file')
    ap.add_argument('--core-minutes', type=float, default=60.0,
                    help='simulated minutes of the core-alone cache comparison (0: skip)')
    a = ap.parse_args()
    if a.role:
        if a.role[0] == 'listen':
            return role_listen(a.role[1])
        if a.role[0] == 'core':
            return role_core(a.role[1], float(a.role[2]))
        return role_bare() if a.role[0] == 'bare' else role_feed(float(a.role[1]))
    if a.core_minutes > 0:
        core_check(a.core_minutes)
    if a.minutes <= 0:
        return 0
    total_s = (a.warmup + a.minutes) * 60.0
    # the shipped parameters, for the node in its namespace (key '/**' instead of its name)
    shipped = (ROOT / 'config' / 'comfort_monitor.yaml').read_text()
    params = Path(tempfile.mkdtemp(prefix='trc-bench-')) / 'comfort_monitor.yaml'
    params.write_text(shipped.replace('\ncomfort_monitor:\n', '\n/**:\n'))
    node = subprocess.Popen([str(BIN / 'comfort_monitor'), '--ros-args', '-r', f'__ns:={NS}',
                             '--params-file', str(params), '-p', f'imu_topic:={IMU_TOPIC}',
                             '-p', f'odom_topic:={ODOM_TOPIC}'],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    bare = subprocess.Popen([sys.executable, __file__, '--role', 'bare'],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    log = Path(tempfile.mkdtemp(prefix='trc-bench-')) / 'listen.json'
    listen = subprocess.Popen([sys.executable, __file__, '--role', 'listen', str(log)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(3.0)
    feed = subprocess.Popen([sys.executable, __file__, '--role', 'feed', str(total_s + 30)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    start = time.monotonic()
    samples: list[tuple[float, float, float]] = []
    try:
        while time.monotonic() - start < total_s:
            time.sleep(a.every)
            if node.poll() is not None or bare.poll() is not None or feed.poll() is not None:
                print('error: a process of the benchmark ended early', file=sys.stderr)
                return 1
            samples.append((time.monotonic() - start, rss_mb(node.pid), rss_mb(bare.pid)))
    finally:
        for p in (feed, node, bare, listen):
            p.send_signal(15)      # SIGTERM: a background shell ignores SIGINT
        for p in (feed, node, bare, listen):
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
    s = np.array(samples)
    keep = s[:, 0] >= a.warmup * 60.0
    t, node_mb, bare_mb = s[keep, 0], s[keep, 1], s[keep, 2]
    ns, bs = slope_mb_per_h(t, node_mb), slope_mb_per_h(t, bare_mb)
    print(f'comfort_monitor RSS over {(t[-1] - t[0]) / 60:.1f} min after {a.warmup:g} min warm-up'
          f' (640 Hz Imu + 50 Hz Odometry, shipped parameters)')
    print(f'  node   {node_mb[0]:6.1f} -> {node_mb[-1]:6.1f} MB, slope {ns:+6.2f} MB/h')
    print(f'  bare   {bare_mb[0]:6.1f} -> {bare_mb[-1]:6.1f} MB, slope {bs:+6.2f} MB/h (baseline)')
    print(f'  node - bare: {ns - bs:+.2f} MB/h (goal < 5 MB/h for the node)')
    got = json.loads(log.read_text()) if log.exists() else {}
    print(f'  ComfortIndex received by the listener: {got.get("index", 0)} '
          f'({got.get("valid", 0)} valid)')
    if a.json:
        Path(a.json).write_text(json.dumps({'t_s': s[:, 0].tolist(), 'node_mb': s[:, 1].tolist(),
                                            'bare_mb': s[:, 2].tolist()}))
    return 0


if __name__ == '__main__':
    sys.exit(main())
