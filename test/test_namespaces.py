"""Two comfort monitors side by side in namespaces /car1 and /car2, on real DDS.

Each is its own process started with ``-r __ns:=/carN`` and the shipped parameter file of the
Tehran sample bags (keyed ``/**``: vertical axis +x, lateral -y, line tehran_line1). Each gets
its own sine on its own relative input topics and publishes on its own namespaced outputs; each
W_z matches its own amplitude, and each reports its own diagnostics on the shared
``/diagnostics``: one status per concern, named ``<node fully-qualified name>: <task>``, so two
cars never collide in an aggregator.
"""
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

rclpy = pytest.importorskip('rclpy')
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from ros_sine import SineFeed, expected_wz  # noqa: E402
from trc_monitor_msgs.msg import ComfortIndex  # noqa: E402

from trc_monitor.monitor.core import DIAGNOSTIC_TASKS  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
PARAMS = ROOT / 'config' / 'comfort_monitor.tehran_line1.yaml'
CARS = {'/car1': 0.2, '/car2': 0.6}          # namespace -> vertical amplitude [m/s^2]


def test_two_namespaced_monitors_each_measure_their_own_input():
    procs = {ns: subprocess.Popen(
        [str(BIN / 'comfort_monitor'), '--ros-args', '-r', f'__ns:={ns}', '--params-file',
         str(PARAMS), '-p', 'window_s:=2.0', '-p', 'hop_s:=1.0', '-p', 'executor:=single'],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True) for ns in CARS}
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node('trc_test_namespaces', context=ctx)
    got = {ns: [] for ns in CARS}
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    for ns in CARS:
        node.create_subscription(ComfortIndex, f'{ns}/trc/comfort_index', got[ns].append, qos)
    statuses: dict[str, set[str]] = {}           # status name -> hardware ids seen
    node.create_subscription(
        DiagnosticArray, '/diagnostics',
        lambda a: [statuses.setdefault(s.name, set()).add(s.hardware_id) for s in a.status],
        10)
    feeds = {ns: SineFeed(node, ns=ns, amp=amp, axis=0) for ns, amp in CARS.items()}
    ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    stop = threading.Event()
    spinner = threading.Thread(target=lambda: [ex.spin_once(timeout_sec=0.05)
                                               for _ in iter(stop.is_set, True)], daemon=True)
    spinner.start()
    try:
        end = time.monotonic() + 20
        while time.monotonic() < end and not all(
                f.imu_pub.get_subscription_count() and f.odom_pub.get_subscription_count()
                for f in feeds.values()):
            time.sleep(0.05)
        for ns, f in feeds.items():
            assert f.imu_pub.get_subscription_count() == 1, f'{ns}: no monitor subscribed'
        assert node.count_subscribers('/imu/data') == 0        # nobody on the global topic
        time.sleep(0.3)
        senders = [threading.Thread(target=f.send, args=(3.1,), kwargs={'speedup': 1.0})
                   for f in feeds.values()]
        for s in senders:
            s.start()
        for s in senders:
            s.join()
        end = time.monotonic() + 5
        while time.monotonic() < end and not (
                all(len(v) >= 2 for v in got.values())
                and all(f'{ns}/comfort_monitor: {task}' in statuses
                        for ns in CARS for task in DIAGNOSTIC_TASKS)):
            time.sleep(0.05)
    finally:
        stop.set()
        spinner.join(timeout=5)
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        outs = {}
        for ns, p in procs.items():
            p.send_signal(signal.SIGINT)
            try:
                outs[ns] = p.communicate(timeout=15)[0]
            except subprocess.TimeoutExpired:
                p.kill()
                outs[ns] = p.communicate()[0]
    for ns, amp in CARS.items():
        assert procs[ns].returncode == 0 and 'Traceback' not in outs[ns], outs[ns]
        msgs = [m for m in got[ns] if m.valid_vertical]
        assert len(msgs) >= 2, (ns, len(got[ns]))
        want = expected_wz(amp, 4.0, 2.0)
        for m in msgs:
            assert m.line == 'tehran_line1'                 # the /** file reached the node
            assert m.wz_vertical == pytest.approx(want, rel=1e-6), ns
    assert expected_wz(0.6, 4.0, 2.0) / expected_wz(0.2, 4.0, 2.0) == pytest.approx(3 ** 0.3)
    # diagnostics apart: each car's node publishes one status per concern under its own name
    for ns in CARS:
        mine = {n for n in statuses if n.startswith(f'{ns}/comfort_monitor: ')}
        assert mine == {f'{ns}/comfort_monitor: {task}' for task in DIAGNOSTIC_TASKS}, statuses
    assert not any(n.startswith('trc_monitor: ') for n in statuses)   # the old fixed name
