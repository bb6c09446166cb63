"""A node executable given ROS arguments that rcl or rclpy refuse: one ``error:`` line, exit 2.

rcl refuses a ``--params-file`` that does not open or parse and a malformed ``-p`` or ``-r``
inside ``rclpy.init``; rclpy refuses ``use_sim_time`` of the wrong type while it builds the
node. Before 2026-12-22 each of these ended in a Python traceback with exit 1 (a hostile
user's review); the project's own parameters were already refused this way.
"""
import os
import subprocess
import sys

import pytest

pytest.importorskip('rclpy')

START = ('import sys; from trc_monitor.ros.entry import comfort_monitor; '
         'sys.exit(comfort_monitor())')


def run(*ros_args):
    env = dict(os.environ, ROS_DOMAIN_ID=str(int(os.environ.get('ROS_DOMAIN_ID', '0')) + 100))
    return subprocess.run([sys.executable, '-c', START, '--ros-args', *ros_args],
                          capture_output=True, text=True, timeout=60, env=env)


def assert_one_error(res, *words):
    assert res.returncode == 2, res.stderr
    assert 'Traceback' not in res.stderr
    errors = [line for line in res.stderr.splitlines() if line.startswith('error: ')]
    assert len(errors) == 1, res.stderr
    assert errors[0].startswith('error: comfort_monitor: ')
    for w in words:
        assert w in errors[0], errors[0]
    assert '.c:' not in errors[0]            # rcl's C source places are taken out


def test_a_parameter_file_that_does_not_exist(tmp_path):
    missing = tmp_path / 'nope.yaml'
    assert_one_error(run('--params-file', str(missing)), str(missing), 'Error opening YAML file')


def test_a_parameter_file_that_does_not_parse(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('comfort_monitor:\n  ros__parameters:\n    wz_warn: [1, 2\n')
    assert_one_error(run('--params-file', str(bad)), str(bad), "Couldn't parse params file")


@pytest.mark.parametrize('arg', ['wz_warn', 'imu_topic:='])
def test_a_malformed_parameter_override(arg):
    assert_one_error(run('-p', arg), f"'-p {arg}'", 'parameter override rule')


def test_use_sim_time_of_the_wrong_type():
    assert_one_error(run('-p', 'use_sim_time:=1'), 'use_sim_time=1 must be a bool, not integer')


def test_trc_launch_in_one_process_with_a_missing_parameter_file(tmp_path):
    """In one process the file reaches rcl when the node is made (its ``cli_args``)."""
    missing = tmp_path / 'nope.yaml'
    env = dict(os.environ, ROS_DOMAIN_ID=str(int(os.environ.get('ROS_DOMAIN_ID', '0')) + 100))
    res = subprocess.run([sys.executable, '-c', START.replace('comfort_monitor', 'trc_launch'),
                          '--params-file', str(missing), 'comfort_monitor'],
                         capture_output=True, text=True, timeout=60, env=env)
    assert res.returncode == 2 and 'Traceback' not in res.stderr, res.stderr
    errors = [line for line in res.stderr.splitlines() if line.startswith('error: ')]
    assert len(errors) == 1 and str(missing) in errors[0] and '.c:' not in errors[0]
    assert 'the ROS arguments are refused' in errors[0]
