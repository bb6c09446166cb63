"""comfort_monitor as a process on real DDS (loopback), fed by a publisher process.

One run of about 12 s checks: ComfortIndex values equal the offline core on the same samples,
segment transitions, an alert firing and clearing, STALE diagnostics once the IMU stops, and a
parameter change rejected with its reason over the ROS parameter service.
"""
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from ros_data import FS, imu_samples, interleave, odom_samples

rclpy = pytest.importorskip('rclpy')
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rcl_interfaces.msg import Parameter as ParameterMsg  # noqa: E402
from rcl_interfaces.msg import ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from trc_monitor_msgs.msg import ComfortAlert, ComfortBlock, ComfortIndex, SegmentComfort  # noqa: E402,E501

from trc_monitor.catalog.lines import get_line  # noqa: E402
from trc_monitor.catalog.vehicles import get_vehicle  # noqa: E402
from trc_monitor.comfort.resample import GridSettings  # noqa: E402
from trc_monitor.comfort.rolling import WindowSettings  # noqa: E402
from trc_monitor.monitor.alerts import AlertSettings  # noqa: E402
from trc_monitor.monitor.core import MonitorCore, MonitorOutput, MonitorSettings  # noqa: E402
from trc_monitor.monitor.position import PositionSettings  # noqa: E402
from trc_monitor.monitor.predictions import PredictionStore  # noqa: E402

HERE = Path(__file__).resolve().parent
BIN = Path(sys.executable).parent
SECONDS, ROUGH = 10.0, 4.0
PARAMS = {'line': 'tehran_line1', 'vehicle': 'tehran_metro', 'start_chainage_m': '0.0',
          'window_s': '2.0', 'hop_s': '0.5', 'raise_windows': '2', 'clear_windows': '2',
          'imu_timeout_s': '0.3', 'odom_timeout_s': '0.5', 'diagnostics_period_s': '0.2'}


def offline():
    """What the core computes from the same samples in the same order and batching."""
    line = get_line('tehran_line1')
    store = PredictionStore(line)
    store.use_paper_model(get_vehicle('tehran_metro'))
    core = MonitorCore(MonitorSettings(
        window=WindowSettings(grid=GridSettings(fs_hz=FS, reorder_s=0.005),
                              window_s=2.0, hop_s=0.5),
        position=PositionSettings(start_chainage_m=0.0),
        alerts=AlertSettings(raise_windows=2, clear_windows=2)), line, store)
    t, acc = imu_samples(SECONDS, rough_until_s=ROUGH)
    ot, ov, ox = odom_samples(SECONDS)
    out, batch = MonitorOutput(), []
    for _, kind, i in interleave(t, ot):
        if kind == 1:
            batch.append(i)
            if len(batch) == 4:
                out.extend(core.push_imu(t[batch], acc[batch]))
                batch = []
        else:
            if batch:
                out.extend(core.push_imu(t[batch], acc[batch]))
                batch = []
            out.extend(core.push_odometry(int(ot[i]), speed_mps=float(ov[i]),
                                          pose_x_m=float(ox[i])))
    return out


@pytest.fixture(scope='module')
def run():
    env = dict(os.environ, PYTHONPATH=str(HERE) + os.pathsep + os.environ.get('PYTHONPATH', ''))
    args = [str(BIN / 'comfort_monitor'), '--ros-args']
    for k, v in PARAMS.items():
        args += ['-p', f'{k}:={v}']
    mon = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           text=True)
    rclpy.init()
    node = rclpy.create_node('trc_test_listener')
    got = {'index': [], 'segment': [], 'alert': [], 'diag': [], 'block': []}
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    latched = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(ComfortIndex, 'trc/comfort_index', got['index'].append, qos)
    node.create_subscription(SegmentComfort, 'trc/segment_comfort', got['segment'].append, qos)
    node.create_subscription(ComfortBlock, 'trc/comfort_block', got['block'].append, qos)
    node.create_subscription(ComfortAlert, 'trc/alerts', got['alert'].append, latched)
    node.create_subscription(DiagnosticArray, '/diagnostics',
                             lambda m: got['diag'].append((time.monotonic(), m)), 10)
    client = node.create_client(SetParameters, '/comfort_monitor/set_parameters')
    stop = threading.Event()
    ex = rclpy.executors.SingleThreadedExecutor()
    ex.add_node(node)
    spinner = threading.Thread(target=lambda: [ex.spin_once(timeout_sec=0.05)
                                               for _ in iter(stop.is_set, True)], daemon=True)
    spinner.start()
    try:
        assert client.wait_for_service(timeout_sec=20), 'comfort_monitor did not come up'
        deadline = time.monotonic() + 10
        while node.count_publishers('trc/comfort_index') == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        feed = subprocess.run([sys.executable, str(HERE / 'ros_feed.py'), str(SECONDS),
                               str(ROUGH)], env=env, capture_output=True, text=True, timeout=60)
        assert feed.returncode == 0, feed.stdout + feed.stderr
        fed_end = time.monotonic()
        time.sleep(1.0)                                     # IMU silent: STALE expected
        req = SetParameters.Request(parameters=[ParameterMsg(
            name='wz_warn', value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                 double_value=-1.0))])
        fut = client.call_async(req)
        deadline = time.monotonic() + 10
        while not fut.done() and time.monotonic() < deadline:
            time.sleep(0.05)
        yield got, fed_end, fut.result(), feed.stdout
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


def test_comfort_index_equals_the_offline_core(run):
    got, _, _, fed = run
    ref = offline()
    assert 'sent imu=6400' in fed
    n = len(ref.indices)
    # windows of 2 s every 0.5 s over 10 s of samples: ends at 2.0, 2.5, ... 9.5 s
    assert n == 16 and len(got['index']) == n, (len(got['index']), fed)
    np.testing.assert_allclose([m.wz_vertical for m in got['index'][:n]],
                               [r.vertical.wz for r in ref.indices], rtol=1e-9)
    np.testing.assert_allclose([m.chainage_m for m in got['index'][:n]],
                               [r.chainage_m for r in ref.indices], rtol=1e-9)


def test_comfort_blocks_equal_the_offline_core(run):
    # EN 12299 C_c per 5 s block, live over DDS = the core on the same samples (1e-9)
    got, _, _, _ = run
    ref = offline().blocks
    # 10 s of samples: the second block waits for samples after 10 s (the reorder hold)
    assert len(ref) == 1 and len(got['block']) == 1
    for m, r in zip(got['block'], ref):
        assert m.valid and not m.period_end and m.nmv == -1.0 and m.nmv_class == ''
        assert m.block_s == pytest.approx(5.0)
        for axis in 'xyz':
            assert getattr(m, f'cc_{axis}_mps2') == pytest.approx(
                getattr(r.block, f'cc_{axis}_mps2'), rel=1e-9)


def test_segment_transitions(run):
    got, _, _, _ = run
    ids = [m.segment_id for m in got['segment']]
    # 15 m/s for 10 s: S01..S04 entered (S04 at 120 m is still open when the feed stops)
    assert ids[:3] == ['S01', 'S02', 'S03'] and got['segment'][1].complete
    assert got['segment'][1].valid and got['segment'][1].wz_measured > 0


def test_alert_fires_and_clears(run):
    got, _, _, _ = run
    absolute = [(m.level, m.active) for m in got['alert']
                if m.reason == ComfortAlert.REASON_ABSOLUTE_LIMIT]
    assert absolute[:2] == [(ComfortAlert.WARN, True), (ComfortAlert.OK, False)]


def test_diagnostics_go_stale_when_the_imu_stops(run):
    got, fed_end, _, _ = run
    # this node's 'imu input' status (other nodes on the domain publish /diagnostics too)
    mine = [(t, s) for t, m in got['diag'] for s in m.status
            if s.name == '/comfort_monitor: imu input']
    # statuses well inside the feed: the feeder process exits 0.4-1 s after its last sample,
    # so a status just before its exit may already see the rate fall
    during = [s for t, s in mine if t < fed_end - 1.5]
    after = [s for t, s in mine if t > fed_end + 0.5]
    assert during and any(s.level != bytes([3]) for s in during)
    assert after and after[-1].level == bytes([3]) and 'no IMU' in after[-1].message
    rates = dict((kv.key, kv.value) for kv in during[-1].values)
    assert 500 < float(rates['imu_rate_hz']) < 800


def test_parameter_rejected_with_its_reason(run):
    _, _, result, _ = run
    assert result is not None
    (res,) = result.results
    assert not res.successful and 'wz_warn=-1.0 must be within [0.01, 10]' in res.reason


def test_trc_launch_starts_the_monitor_and_stops_on_sigint():
    # a domain of its own: the module's other monitor is not in it, so the one publisher seen
    # is the launched monitor's, and SIGINT cannot reach it before its handler is set (a
    # count of the shared domain, under load, once saw the other monitor late and signalled
    # the launched one while it was still importing)
    domain = int(os.environ['ROS_DOMAIN_ID']) + 100
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node('trc_test_launch_probe', context=ctx)
    proc = subprocess.Popen([str(BIN / 'trc_launch'), '--processes'], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True,
                            env=dict(os.environ, ROS_DOMAIN_ID=str(domain)))
    try:
        deadline = time.monotonic() + 20
        while (node.count_publishers('/trc/comfort_index') == 0
               and time.monotonic() < deadline):
            time.sleep(0.1)
        assert node.count_publishers('/trc/comfort_index') == 1
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=15) == 0, proc.stdout.read() if proc.stdout else ''


@pytest.mark.parametrize('exe', ['trc_launch', 'comfort_monitor', 'interaction_sim'])
def test_stopped_while_starting_exits_0_without_a_traceback(exe):
    # SIGINT 0.3 s after the start reaches the node while Python still imports it, before the
    # node sets its handler (trc_launch passes it on to its monitor): a clean stop, as later
    env = dict(os.environ, ROS_DOMAIN_ID=str(int(os.environ['ROS_DOMAIN_ID']) + 100))
    args = [str(BIN / exe)] + (['--processes'] if exe == 'trc_launch' else [])
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env, start_new_session=True)
    time.sleep(0.3)
    proc.send_signal(signal.SIGINT)
    try:
        out, _ = proc.communicate(timeout=15)
    except subprocess.TimeoutExpired:       # ran on: fail, and leave nothing of it running
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
        pytest.fail(f'{exe} still ran 15 s after SIGINT:\n{out}')
    assert proc.returncode == 0, out
    assert 'Traceback' not in out and 'KeyboardInterrupt' not in out, out


def test_ctrl_c_while_trc_launch_starts_its_nodes_leaves_none_running(monkeypatch):
    # the SIGINT lands while the second of the sim launch's two nodes starts: the first, already
    # running, must be stopped too (before the fix the launcher exited 0 and left it orphaned)
    from trc_monitor.ros import launch
    from trc_monitor.ros.launch_file import find_launch_file, read_launch_file
    monkeypatch.setenv('ROS_DOMAIN_ID', str(int(os.environ['ROS_DOMAIN_ID']) + 100))
    real = subprocess.Popen
    started = []

    def popen(*args, **kw):
        if started:
            os.kill(os.getpid(), signal.SIGINT)       # Ctrl-C, as the second child starts
        started.append(real(*args, **kw))
        return started[-1]

    monkeypatch.setattr(launch.subprocess, 'Popen', popen)
    before = signal.getsignal(signal.SIGINT)
    nodes = read_launch_file(find_launch_file('comfort_monitor_sim'), {})
    assert len(nodes) == 2
    assert launch.run_processes(nodes) == 0
    assert len(started) == 2 and all(c.poll() is not None for c in started)
    assert signal.getsignal(signal.SIGINT) is before       # the caller's handler back
