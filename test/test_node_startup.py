"""Start-up of both comfort monitor processes with bad parameters: one error line, no traceback."""
import signal
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip('rclpy')
BIN = Path(sys.executable).parent


def start(exe, *params):
    args = [str(BIN / exe), '--ros-args']
    for p in params:
        args += ['-p', p]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=60)
    return proc.returncode, proc.stdout + proc.stderr


@pytest.mark.parametrize(('exe', 'param', 'message'), [
    ('comfort_monitor', 'wz_warn:=abc', "wz_warn='abc' must be a number"),
    ('comfort_monitor', 'wz_warn:=50.0', 'wz_warn=50.0 must be within [0.01, 10]'),
    ('comfort_monitor', 'imu_batch:=2.5', 'imu_batch=2.5 must be an integer'),
    ('comfort_monitor', 'vertical_axis:=up', "vertical_axis='up' must be one of '+x'"),
    ('managed_comfort_monitor', 'wz_warn:=abc', "wz_warn='abc' must be a number"),
])
def test_a_bad_start_parameter_is_one_line_and_exit_2(exe, param, message):
    code, text = start(exe, param)
    assert code == 2, text
    assert 'Traceback' not in text
    lines = [ln for ln in text.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith(f'error: {exe}: {message}'), text


def test_an_integer_for_a_double_is_accepted_at_start_up():
    import rclpy
    from rcl_interfaces.msg import ParameterType
    from rcl_interfaces.srv import GetParameters
    proc = subprocess.Popen([str(BIN / 'comfort_monitor'), '--ros-args', '-p', 'wz_warn:=3',
                             '-p', 'wz_error:=5'], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node('trc_test_startup_probe', context=ctx)
    try:
        client = node.create_client(GetParameters, '/comfort_monitor/get_parameters')
        assert client.wait_for_service(timeout_sec=30), 'comfort_monitor did not come up'
        fut = client.call_async(GetParameters.Request(names=['wz_warn', 'wz_error']))
        ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.spin_until_future_complete(fut, timeout_sec=10)
        values = fut.result().values
        assert [(v.type, v.double_value) for v in values] == [
            (ParameterType.PARAMETER_DOUBLE, 3.0), (ParameterType.PARAMETER_DOUBLE, 5.0)]
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        proc.send_signal(signal.SIGINT)
        out = proc.communicate(timeout=20)[0]
    assert proc.returncode == 0 and 'Traceback' not in out, out
