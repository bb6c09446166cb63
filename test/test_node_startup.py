"""Start-up of both comfort monitor processes with bad parameters: one error line, no traceback."""
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip('rclpy')
BIN = Path(sys.executable).parent


def start(exe, *params, wait_s=None):
    args = [str(BIN / exe), '--ros-args']
    for p in params:
        args += ['-p', p]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ))
    if wait_s is not None:
        try:
            proc.wait(timeout=wait_s)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=20)
    return proc.returncode, out + err


@pytest.mark.parametrize('exe', ['comfort_monitor', 'managed_comfort_monitor'])
@pytest.mark.parametrize(('param', 'message'), [
    ('wz_warn:=abc', "wz_warn='abc' must be a number"),
    ('wz_warn:=50.0', 'wz_warn=50.0 must be within [0.01, 10]'),
    ('imu_batch:=2.5', 'imu_batch=2.5 must be an integer'),
    ('vertical_axis:=up', "vertical_axis='up' must be one of '+x'"),
])
def test_a_bad_start_parameter_is_one_line_and_exit_2(exe, param, message):
    code, text = start(exe, param)
    assert code == 2, text
    assert 'Traceback' not in text
    lines = [ln for ln in text.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith(f'error: {exe}: {message}'), text


def test_an_integer_for_a_double_is_accepted_at_start_up():
    code, text = start('comfort_monitor', 'wz_warn:=3', 'wz_error:=5', wait_s=2.0)
    assert code == 0 and 'Traceback' not in text, text
