"""managed_comfort_monitor over real DDS: transitions through its lifecycle services.

The monitor runs as its own process; this process calls ``/comfort_monitor/change_state`` and
``/comfort_monitor/get_state``, feeds Imu and Odometry and counts what comes out: output flows
only while the node is active, and its W_z is the reference W_z of the fed sine.
"""
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

rclpy = pytest.importorskip('rclpy')
from lifecycle_msgs.msg import State, Transition  # noqa: E402
from lifecycle_msgs.srv import ChangeState, GetState  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from ros_sine import SineFeed, closed_form_wz, expected_wz  # noqa: E402
from trc_monitor_msgs.msg import ComfortIndex  # noqa: E402

BIN = Path(sys.executable).parent
PARAMS = ('line:=tehran_line1', 'vehicle:=tehran_metro', 'start_chainage_m:=0.0',
          'window_s:=2.0', 'hop_s:=1.0', 'diagnostics_period_s:=0.2')


def start_monitor(*params):
    args = [str(BIN / 'managed_comfort_monitor'), '--ros-args']
    for p in params:
        args += ['-p', p]
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def stop_monitor(proc):
    proc.send_signal(signal.SIGINT)
    try:
        out, _ = proc.communicate(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return proc.returncode, out


class Client:
    """A test node: lifecycle clients, a ComfortIndex counter and a background spinner."""

    def __init__(self, name):
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node(name, context=self.ctx)
        self.change = self.node.create_client(ChangeState, '/comfort_monitor/change_state')
        self.get = self.node.create_client(GetState, '/comfort_monitor/get_state')
        self.index = []
        self.node.create_subscription(ComfortIndex, '/trc/comfort_index', self.index.append,
                                      QoSProfile(depth=1000,
                                                 reliability=ReliabilityPolicy.RELIABLE))
        self.ex = rclpy.executors.SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.stop = threading.Event()
        self.spinner = threading.Thread(target=lambda: [self.ex.spin_once(timeout_sec=0.05)
                                                        for _ in iter(self.stop.is_set, True)],
                                        daemon=True)
        self.spinner.start()

    def call(self, client, req, timeout=10.0):
        fut = client.call_async(req)
        end = time.monotonic() + timeout
        while not fut.done() and time.monotonic() < end:
            time.sleep(0.02)
        assert fut.done(), f'no answer from {client.srv_name}'
        return fut.result()

    def transition(self, tid):
        return self.call(self.change, ChangeState.Request(transition=Transition(id=tid))).success

    def state(self):
        return self.call(self.get, GetState.Request()).current_state.id

    def close(self):
        self.stop.set()
        self.spinner.join(timeout=5)
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)


def settle(c, timeout=3.0):
    """Wait until no ComfortIndex arrived for 0.5 s; the count then."""
    end = time.monotonic() + timeout
    last = len(c.index)
    quiet_since = time.monotonic()
    while time.monotonic() < end:
        time.sleep(0.1)
        if len(c.index) != last:
            last, quiet_since = len(c.index), time.monotonic()
        elif time.monotonic() - quiet_since > 0.5:
            break
    return len(c.index)


def test_output_flows_only_while_active():
    mon = start_monitor(*PARAMS)
    c = Client('trc_test_lifecycle')
    try:
        assert c.get.wait_for_service(timeout_sec=20), 'managed_comfort_monitor did not come up'
        assert c.state() == State.PRIMARY_STATE_UNCONFIGURED
        feed = SineFeed(c.node, amp=0.3)
        assert c.node.count_subscribers('/imu/data') == 0
        feed.send(1.0)
        assert c.transition(Transition.TRANSITION_CONFIGURE)
        assert c.state() == State.PRIMARY_STATE_INACTIVE
        assert c.node.count_subscribers('/imu/data') == 0      # inactive: not listening
        assert c.transition(Transition.TRANSITION_ACTIVATE)
        assert c.state() == State.PRIMARY_STATE_ACTIVE
        end = time.monotonic() + 5
        while c.node.count_subscribers('/imu/data') == 0 and time.monotonic() < end:
            time.sleep(0.05)
        time.sleep(0.3)
        feed.send(4.0)              # 4 s of 2 s windows every 1 s: two or more
        active = settle(c)
        assert active >= 2, active
        good = [m for m in c.index if m.valid_vertical]
        assert good, [m.valid_vertical for m in c.index]
        assert expected_wz(0.3, 4.0, 2.0) == pytest.approx(closed_form_wz(0.3, 4.0), rel=5e-3)
        for m in good:
            assert m.wz_vertical == pytest.approx(expected_wz(0.3, 4.0, 2.0), rel=1e-6)

        assert c.transition(Transition.TRANSITION_DEACTIVATE)
        assert c.state() == State.PRIMARY_STATE_INACTIVE
        feed.send(3.0)
        assert settle(c) == active                          # nothing while inactive

        assert c.transition(Transition.TRANSITION_ACTIVATE)  # the state was kept: it goes on
        time.sleep(0.5)
        feed.send(3.0)
        assert settle(c) > active
        assert c.transition(Transition.TRANSITION_DEACTIVATE)
        assert c.transition(Transition.TRANSITION_CLEANUP)
        assert c.state() == State.PRIMARY_STATE_UNCONFIGURED
        assert c.node.count_publishers('/trc/comfort_index') == 0
        assert c.transition(Transition.TRANSITION_UNCONFIGURED_SHUTDOWN)
        assert c.state() == State.PRIMARY_STATE_FINALIZED
    finally:
        c.close()
        code, out = stop_monitor(mon)
    assert code == 0 and 'Traceback' not in out, out


def test_a_bad_line_fails_configure_and_stays_unconfigured():
    mon = start_monitor('line:=no_such_line')
    c = Client('trc_test_lifecycle_bad')
    try:
        assert c.get.wait_for_service(timeout_sec=20), 'managed_comfort_monitor did not come up'
        assert not c.transition(Transition.TRANSITION_CONFIGURE)
        assert c.state() == State.PRIMARY_STATE_UNCONFIGURED
    finally:
        c.close()
        code, out = stop_monitor(mon)
    assert code == 0 and 'Traceback' not in out, out
    assert "configure failed: line 'no_such_line' is not in the catalog" in out
