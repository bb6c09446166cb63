"""comfort_monitor on real DDS: CPU share, loss against IMU rate, latency, memory.

Run: ./tools/bootstrap.sh && .venv/bin/python benchmarks/bench_monitor.py [--quick]

Every figure comes from processes started by this script on this machine, in one run:

* **CPU share** of one core of the node process (utime + stime from /proc over the steady part of
  a 640 Hz IMU + 50 Hz odometry feed), for the node as shipped and for a plain variant
  (SingleThreadedExecutor, message objects, one core call per message), against a **bare
  subscriber** of the same topics that does nothing (the baseline: the cost of rclpy alone).
* **Loss** at increasing IMU rates: messages published against samples the node counted.
* **Latency** from the publication of the last sample of a window to the arrival of its
  ComfortIndex at a listener (CLOCK_MONOTONIC is one clock for all processes).
* **Memory** of the monitor core after one simulated hour at 640 Hz against after one minute
  (RSS of a child process).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

BIN = Path(sys.executable).parent
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))
os.environ.setdefault('ROS_LOG_DIR', tempfile.mkdtemp(prefix='trc-bench-log-'))
TICK = os.sysconf('SC_CLK_TCK')
MONITOR_PARAMS = ['line:=tehran_line1', 'vehicle:=tehran_metro', 'start_chainage_m:=0.0']


def cpu_s(pid: int) -> float:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def rss_mb(pid: int | str = 'self') -> float:
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) / 1024
    return float('nan')


# ---- child roles ---------------------------------------------------------------------------
def role_bare() -> int:
    import rclpy
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Imu

    from trc_monitor.ros.comfort_monitor import SENSOR_QOS
    from trc_monitor.ros.spinning import init, make_executor, spin_until_stopped
    stop = init(sys.argv)
    node = rclpy.create_node('bare_subscriber')
    node.create_subscription(Imu, '/imu/data', lambda m: None, SENSOR_QOS)
    node.create_subscription(Odometry, '/odom', lambda m: None, SENSOR_QOS)
    ex = make_executor('single')
    ex.add_node(node)
    spin_until_stopped(ex, stop)
    return 0


def role_feed(rate_hz: float, seconds: float, log: str) -> int:
    """Publish Imu at rate_hz and Odometry at 50 Hz at their pace; log send times."""
    import rclpy
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Imu

    from trc_monitor.ros.convert import to_time
    rclpy.init()
    node = rclpy.create_node('bench_feed')
    ip = node.create_publisher(Imu, '/imu/data', 100)
    op = node.create_publisher(Odometry, '/odom', 100)
    deadline = time.monotonic() + 20
    while ip.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    n = int(round(rate_hz * seconds)) // 4 * 4
    t0 = 1_700_000_000_000_000_000
    imu, odom = Imu(), Odometry()
    rng = np.random.default_rng(0)
    z = 9.80665 + 0.2 * rng.standard_normal(n)
    odom_every = max(1, int(round(rate_hz / 50)))
    sent = np.empty(n)
    start = time.monotonic()
    for i in range(n):
        due = start + i / rate_hz
        d = due - time.monotonic()
        if d > 0:
            time.sleep(d)
        stamp = t0 + int(round(i * 1e9 / rate_hz))
        if i % odom_every == 0:
            odom.header.stamp = to_time(stamp)
            odom.twist.twist.linear.x = 15.0
            odom.pose.pose.position.x = 15.0 * i / rate_hz
            op.publish(odom)
        imu.header.stamp = to_time(stamp)
        imu.linear_acceleration.z = float(z[i])
        ip.publish(imu)
        sent[i] = time.monotonic()
    Path(log).write_text(json.dumps({'n': n, 't0': t0, 'rate': rate_hz,
                                     'sent': sent.tolist(), 'end': time.monotonic()}))
    node.destroy_node()
    rclpy.shutdown()
    return 0


def role_memory(minutes: float) -> int:
    from trc_monitor.catalog.lines import get_line
    from trc_monitor.catalog.vehicles import get_vehicle
    from trc_monitor.comfort.resample import GridSettings
    from trc_monitor.comfort.rolling import WindowSettings
    from trc_monitor.monitor.core import MonitorCore, MonitorSettings
    from trc_monitor.monitor.position import PositionSettings
    from trc_monitor.monitor.predictions import PredictionStore
    line = get_line('tehran_line1')
    store = PredictionStore(line)
    store.use_paper_model(get_vehicle('tehran_metro'))
    core = MonitorCore(MonitorSettings(window=WindowSettings(grid=GridSettings(fs_hz=640.0,
                                                                               reorder_s=0.005)
                                                             ),
                                       position=PositionSettings(start_chainage_m=0.0)),
                       line, store)
    rng = np.random.default_rng(1)
    fs, t0 = 640, 1_000_000_000
    out = {}
    for sec in range(int(minutes * 60)):
        k = np.arange(sec * fs, (sec + 1) * fs)
        t = t0 + k * 1_562_500
        acc = np.c_[np.zeros(fs), 0.05 * rng.standard_normal(fs),
                    9.80665 + 0.1 * rng.standard_normal(fs)]
        for j in range(0, fs, 64):
            core.push_imu(t[j:j + 64], acc[j:j + 64])
        for j in range(50):
            ts = t0 + sec * 1_000_000_000 + j * 20_000_000
            # a train shuttling over the 1 km line, so segments keep being traversed
            x = (ts - t0) * 1e-9 * 15.0 % 2000.0
            core.push_odometry(ts, speed_mps=15.0, pose_x_m=x if x < 1000 else 2000 - x)
        if sec + 1 in (60, int(minutes * 60)):
            out[str(sec + 1)] = rss_mb()
    print(json.dumps(out))
    return 0


# ---- orchestration -------------------------------------------------------------------------
def start(args: list[str]) -> subprocess.Popen:
    return subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def stop(p: subprocess.Popen) -> None:
    p.send_signal(2)
    try:
        p.wait(timeout=10)
    except subprocess.TimeoutExpired:
        p.kill()


class Listener:
    """Collects ComfortIndex arrival times and the node's last diagnostics."""

    def __init__(self) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from trc_monitor_msgs.msg import ComfortIndex
        self.rclpy = rclpy
        rclpy.init()
        self.node = rclpy.create_node('bench_listener')
        self.index: list[tuple[float, int]] = []
        self.diag: dict[str, str] = {}
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(ComfortIndex, 'trc/comfort_index', self._on_index, qos)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 10)
        self._stop = threading.Event()
        self._ex = rclpy.executors.SingleThreadedExecutor()
        self._ex.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set():
            self._ex.spin_once(timeout_sec=0.05)

    def _on_index(self, m) -> None:
        self.index.append((time.monotonic(),
                           m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec))

    def _on_diag(self, m) -> None:
        self.diag = {kv.key: kv.value for st in m.status for kv in st.values}

    def reset(self) -> None:
        self.index, self.diag = [], {}

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.node.destroy_node()
        self.rclpy.shutdown()


def measure(subject: list[str], rate: float, seconds: float, listener: Listener | None
            ) -> dict:
    log = tempfile.mktemp(suffix='.json')
    node = start(subject)
    time.sleep(1.5)
    feed = start([sys.executable, __file__, '--role', 'feed', str(rate), str(seconds), log])
    time.sleep(3.0)
    c0, w0 = cpu_s(node.pid), time.monotonic()
    time.sleep(max(1.0, seconds - 4.0))
    c1, w1 = cpu_s(node.pid), time.monotonic()
    feed.wait(timeout=seconds + 60)
    fed_end = time.monotonic()
    time.sleep(2.5)                               # let the last diagnostics arrive
    out = {'cpu_pct': 100 * (c1 - c0) / (w1 - w0), 'rss_mb': rss_mb(node.pid)}
    stop(node)
    data = json.loads(Path(log).read_text())
    os.unlink(log)
    out['sent'] = data['n']
    sent_t = data['sent']
    out['achieved_hz'] = (len(sent_t) - 1) / (sent_t[-1] - sent_t[0])
    if listener is not None:
        out['received'] = int(listener.diag.get('imu_samples', '0'))
        lat = []
        sent = np.array(data['sent'])
        period = 1e9 / data['rate']
        for recv, t_end in listener.index:
            if recv > fed_end:
                continue        # flushed at shutdown, after the stream ended: not live latency
            last = int(np.ceil((t_end - data['t0']) / period)) - 1   # last sample before t_end
            if 0 <= last < sent.size:
                lat.append(1e3 * (recv - sent[last]))
        out['latency_ms'] = lat
        listener.reset()
    return out


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument('--role', nargs='+')
    ap.add_argument('--quick', action='store_true', help='10 s instead of 60 s loss runs')
    a = ap.parse_args()
    if a.role:
        r = a.role
        return {'bare': lambda: role_bare(), 'feed': lambda: role_feed(float(r[1]), float(r[2]),
                r[3]), 'memory': lambda: role_memory(float(r[1]))}[r[0]]()
    cpu_s_run = 12.0 if a.quick else 20.0
    loss_s = 10.0 if a.quick else 60.0
    monitor = [str(BIN / 'comfort_monitor'), '--ros-args'] + sum(
        (['-p', p] for p in MONITOR_PARAMS), [])
    plain = monitor + ['-p', 'executor:=single', '-p', 'raw_imu:=false', '-p', 'imu_batch:=1']
    listener = Listener()
    print(f'CPU share of one core, 640 Hz Imu + 50 Hz Odometry ({cpu_s_run:g} s runs)')
    bare = measure([sys.executable, __file__, '--role', 'bare'], 640, cpu_s_run, None)
    print(f'  bare subscriber (baseline)      {bare["cpu_pct"]:5.1f} %')
    rows = {}
    for name, cmd in (('comfort_monitor as shipped', monitor),
                      ('plain variant', plain)):
        rows[name] = measure(cmd, 640, cpu_s_run, listener)
        r = rows[name]
        print(f'  {name:<31} {r["cpu_pct"]:5.1f} %  ({r["cpu_pct"] / bare["cpu_pct"]:.2f} x '
              f'bare; received {r["received"]}/{r["sent"]})')
    lat = np.array(rows['comfort_monitor as shipped']['latency_ms'])
    if lat.size:
        print(f'Latency last sample -> ComfortIndex (n={lat.size}): p50 '
              f'{np.percentile(lat, 50):.1f} ms, p99 {np.percentile(lat, 99):.1f} ms, '
              f'max {lat.max():.1f} ms')
    print(f'Loss against IMU rate ({loss_s:g} s each)')
    for rate in (640, 1000, 2000, 3000):
        r = measure(monitor, rate, loss_s, listener)
        lost = r['sent'] - r['received']
        print(f'  {rate:5d} Hz (published at {r["achieved_hz"]:.0f} Hz): sent {r["sent"]}, '
              f'counted {r["received"]}, lost {lost} ({100 * lost / r["sent"]:.3f} %), '
              f'node CPU {r["cpu_pct"]:.1f} %')
    listener.close()
    mem = json.loads(subprocess.run([sys.executable, __file__, '--role', 'memory', '60'],
                                    capture_output=True, text=True, check=True).stdout)
    print(f'Monitor core RSS: {mem["60"]:.1f} MB after 1 min, {mem["3600"]:.1f} MB after '
          f'60 min of 640 Hz data (growth {mem["3600"] - mem["60"]:+.1f} MB)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
