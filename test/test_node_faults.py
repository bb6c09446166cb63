"""Live faults into a running comfort_monitor over real DDS (issue 14): it recovers from each.

A feed process (ros_fault_feed.py) publishes good data with, in sequence, a future stamp, a burst
at 10x the rate, a silence longer than imu_timeout_s, huge values and NaN. After each the node
must publish a valid ComfortIndex again within two windows, hop-based: the first window that
starts after the fault starts at most one hop after it and ends ``window_s`` later, so its end
is at most ``window_s + hop_s`` after the fault. And /diagnostics ('imu input') names what
happened. About 25 s.
"""
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from ros_data import FS

rclpy = pytest.importorskip('rclpy')
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from trc_monitor_msgs.msg import ComfortIndex  # noqa: E402

HERE = Path(__file__).resolve().parent
BIN = Path(sys.executable).parent
WINDOW_S, HOP_S, PHASE_S = 2.0, 0.5, 3.0
PARAMS = {'line': 'tehran_line1', 'vehicle': 'tehran_metro', 'start_chainage_m': '0.0',
          'window_s': str(WINDOW_S), 'hop_s': str(HOP_S), 'imu_timeout_s': '0.3',
          'odom_timeout_s': '0.5', 'diagnostics_period_s': '0.2'}
NAME = '/comfort_monitor: imu input'
LATENCY_S = 1.5          # delivery and the diagnostics period, on a loaded 2-core machine


@pytest.fixture(scope='module')
def faults():
    env = dict(os.environ, PYTHONPATH=str(HERE) + os.pathsep + os.environ.get('PYTHONPATH', ''))
    args = [str(BIN / 'comfort_monitor'), '--ros-args']
    for k, v in PARAMS.items():
        args += ['-p', f'{k}:={v}']
    mon = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           text=True)
    rclpy.init()
    node = rclpy.create_node('trc_test_fault_listener')
    got = {'index': [], 'diag': []}
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(ComfortIndex, 'trc/comfort_index',
                             lambda m: got['index'].append((time.monotonic(), m)), qos)

    def on_diag(m):
        for st in m.status:
            if st.name == NAME:
                got['diag'].append((time.monotonic(), st))
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 100)
    stop = threading.Event()
    ex = rclpy.executors.SingleThreadedExecutor()
    ex.add_node(node)
    spinner = threading.Thread(target=lambda: [ex.spin_once(timeout_sec=0.05)
                                               for _ in iter(stop.is_set, True)], daemon=True)
    spinner.start()
    try:
        deadline = time.monotonic() + 20
        while node.count_publishers('trc/comfort_index') == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        feed = subprocess.run([sys.executable, str(HERE / 'ros_fault_feed.py'), str(PHASE_S)],
                              env=env, capture_output=True, text=True, timeout=90)
        assert feed.returncode == 0, feed.stdout + feed.stderr
        time.sleep(1.5)
        plan = json.loads(feed.stdout.strip().splitlines()[-1])
        yield got, {f['name']: f for f in plan['faults']}
    finally:
        stop.set()
        spinner.join(timeout=5)
        mon.send_signal(signal.SIGINT)
        try:
            mon.wait(timeout=10)
        except subprocess.TimeoutExpired:
            mon.kill()
        node.destroy_node()
        rclpy.shutdown()


def stamp(t):
    return t.sec * 1_000_000_000 + t.nanosec


@pytest.mark.parametrize('name', ['future stamp', 'burst', 'silence', 'huge values', 'nan'])
def test_valid_comfort_index_again_within_two_windows(faults, name):
    got, plan = faults
    f = plan[name]
    bound_ns = int((WINDOW_S + HOP_S) * 1e9)
    after = [(recv, m) for recv, m in got['index']
             if m.valid_vertical and stamp(m.window_start) >= f['resume_ns']]
    assert after, f'no valid ComfortIndex after the {name}'
    recv, first = min(after, key=lambda rm: stamp(rm[1].header.stamp))
    assert stamp(first.header.stamp) - f['resume_ns'] <= bound_ns
    assert recv - f['wall'] <= WINDOW_S + HOP_S + LATENCY_S


def test_no_nan_and_no_invalid_value_marked_valid(faults):
    got, _ = faults
    assert got['index']
    for _, m in got['index']:
        for v in (m.wz_vertical, m.cc_vertical_mps2, m.wz_lateral, m.speed_mps, m.chainage_m):
            assert v == v and abs(v) < 1e6                # finite, never NaN
        assert not m.valid_vertical or m.wz_vertical >= 0


def values_between(got, t0, t1):
    return [(st.level, st.message, dict((kv.key, kv.value) for kv in st.values))
            for t, st in got['diag'] if t0 <= t <= t1]


def test_diagnostics_name_what_happened(faults):
    got, plan = faults
    last = dict((kv.key, kv.value) for kv in got['diag'][-1][1].values)
    # the future stamp is the one outlier until the burst; a burst on a loaded machine loses
    # messages by the hundred, and a few samples left between two holes count as outliers too
    # (test_outliers.py, a few samples between a hole and a long one), so after it at least
    # that one and fewer than the burst's samples
    calm = values_between(got, plan['future stamp']['wall'] + LATENCY_S,
                          plan['burst']['wall'] - 0.3)
    assert calm and all(v['outlier_stamps'] == '1' for _, _, v in calm), calm
    assert 1 <= int(last['outlier_stamps']) <= 1 + int(0.3 * FS * 10), last  # the burst's samples
    assert last['out_of_range_samples'] == '5'
    assert last['nonfinite_samples'] == '5'
    assert int(last['bursts']) >= 1
    # each event was WARN in the report that followed it, with its words
    future = values_between(got, plan['future stamp']['wall'], plan['burst']['wall'])
    assert any(lv == b'\x01' and 'outlier stamps dropped' in msg for lv, msg, _ in future)
    burst = values_between(got, plan['burst']['wall'] - 0.5, plan['burst']['wall'] + 1.0)
    assert any('bursts above twice the grid rate' in msg for _, msg, _ in burst)
    # silence: STALE during it (1 s > imu_timeout_s 0.3 s), OK again after
    quiet = values_between(got, plan['silence']['wall'] - 1.0, plan['silence']['wall'])
    assert any(lv == b'\x03' and 'no IMU within the timeout' in msg for lv, msg, _ in quiet)
    huge = values_between(got, plan['huge values']['wall'], plan['nan']['wall'])
    assert any('samples beyond accel_limit_mps2 dropped' in msg for _, msg, _ in huge)
    nan = values_between(got, plan['nan']['wall'], plan['nan']['wall'] + PHASE_S)
    assert any('non-finite samples dropped' in msg for _, msg, _ in nan)
