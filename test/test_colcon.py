"""The ROS 2 workspace path: a plain ``colcon build`` of the repository in ``src/``.

One throwaway workspace per module: the tracked files (``git ls-files``) are copied into
``src/trc_monitor`` and the venv's ROS wheels are the underlay (``AMENT_PREFIX_PATH`` and
``CMAKE_PREFIX_PATH`` set to it, as docs/ros2-setup.md says; the wheels ship no setup script).
Then: discovery, the build, the install space used as ``source install/setup.bash`` leaves it,
comfort_monitor started from ``lib/trc_monitor/`` on a bag played into it (equal to
``trc replay``), ``trc_launch --processes`` from the install, ``colcon test`` with its counts,
and ``--symlink-install``. Select with ``-m colcon`` (deselect with ``-m 'not colcon'``): two
workspace builds, each 25–30 s of CPU, most of it the interface build.
"""
import importlib.util
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from bag_data import sine_recording

from trc_monitor.storage.playback import recording_typestore
from trc_monitor.storage.writer import write_recording

pytestmark = pytest.mark.colcon
ROOT = Path(__file__).resolve().parents[1]
VENV = Path(sys.prefix)
#: the subset colcon test runs (CMakeLists.txt, _fast_tests), one ctest test per file
FAST_TESTS = re.search(r'set\(_fast_tests ([\w\s]+)\)',
                       (ROOT / 'CMakeLists.txt').read_text()).group(1).split()
PARAMS = """comfort_monitor:
  ros__parameters:
    line: tehran_line1
    vehicle: tehran_metro
    start_chainage_m: 0.0
    vertical_axis: '+z'
    lateral_axis: 'none'
"""


def underlay_env():
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(('AMENT_', 'COLCON_', 'CMAKE_', 'PYTHON'))}
    env.update(VIRTUAL_ENV=str(VENV), PATH=f'{VENV / "bin"}:{env.get("PATH", "/usr/bin:/bin")}',
               AMENT_PREFIX_PATH=str(VENV), CMAKE_PREFIX_PATH=str(VENV))
    return env


def run(ws, *cmd, timeout=300, env=None):
    proc = subprocess.run(cmd, cwd=ws, capture_output=True, text=True, timeout=timeout,
                          env=env or underlay_env())
    assert proc.returncode == 0, f'{cmd}: {proc.stdout[-3000:]}\n{proc.stderr[-3000:]}'
    return proc.stdout


def sourced(ws, command, timeout=60, install='install'):
    """``command`` in bash after ``source install/setup.bash``, as a user's shell runs it."""
    return run(ws, 'bash', '-c', f'source {install}/setup.bash && {command}', timeout=timeout)


@pytest.fixture(scope='module')
def ws(tmp_path_factory):
    ws = tmp_path_factory.mktemp('ros2_ws')
    src = ws / 'src' / 'trc_monitor'
    files = subprocess.run(['git', 'ls-files', '-z'], cwd=ROOT, capture_output=True,
                           check=True).stdout.decode().split('\0')
    for f in filter(None, files):
        if (ROOT / f).is_file():
            (src / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / f, src / f)
    run(ws, 'colcon', 'build', timeout=600)
    return ws


def test_colcon_discovers_the_root_package_and_not_a_hidden_nested_one(ws):
    listed = run(ws, 'colcon', 'list')
    assert re.fullmatch(r'trc_monitor\s+src/trc_monitor\s+\(ros\.ament_cmake\)\n', listed)
    # msg_defs/ is not a package of its own to colcon: the root one builds it, so nothing that
    # trc_monitor needs is left out of a plain build (the break of issue 13)
    graph = run(ws, 'colcon', 'graph')
    assert graph.split() == ['trc_monitor', '+']


def test_the_install_space_holds_both_packages(ws):
    prefix = ws / 'install' / 'trc_monitor'
    index = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
    assert {p.name for p in index.iterdir()} >= {'trc_monitor', 'trc_monitor_msgs'}
    assert (prefix / 'share' / 'trc_monitor_msgs' / 'msg' / 'ComfortIndex.msg').is_file()
    for f in ('package.xml', 'config/comfort_monitor.yaml', 'launch/comfort_monitor.launch.xml',
              'launch/comfort_monitor_sim.launch.py'):
        assert (prefix / 'share' / 'trc_monitor' / f).is_file(), f
    out = sourced(ws, 'cd / && python3 -c "import trc_monitor, trc_monitor_msgs.msg as m; '
                      'print(trc_monitor.__file__); print(m.ComfortIndex.__module__)"')
    where, module = out.split()
    assert where.startswith(str(prefix)) and module == 'trc_monitor_msgs.msg._comfort_index'


def test_every_console_script_is_installed_where_ros2_run_looks(ws):
    spec = importlib.util.spec_from_file_location('console_scripts',
                                                  ROOT / 'cmake' / 'console_scripts.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    console_scripts = module.console_scripts
    lib = ws / 'install' / 'trc_monitor' / 'lib' / 'trc_monitor'
    assert sorted(p.name for p in lib.iterdir()) == sorted(console_scripts(ROOT / 'setup.py'))
    out = sourced(ws, f'cd / && {lib}/trc catalog lines')
    assert 'tehran_line1' in out


def test_comfort_monitor_from_the_install_publishes_what_replay_computes(ws, tmp_path):
    from rosbags.highlevel import AnyReader
    lib = ws / 'install' / 'trc_monitor' / 'lib' / 'trc_monitor'
    env = underlay_env()
    env['ROS_DOMAIN_ID'] = str((int(os.environ['ROS_DOMAIN_ID']) + 61) % 232)
    bag = write_recording(tmp_path / 'in', sine_recording(8.0))
    params = tmp_path / 'params.yaml'
    params.write_text(PARAMS)
    out = tmp_path / 'rec'
    setup = f'source {ws}/install/setup.bash && exec '
    mon = subprocess.Popen(['bash', '-c', setup + f'{lib}/comfort_monitor --ros-args '
                            f'--params-file {params}'], cwd=tmp_path, env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    rec = subprocess.Popen(['bash', '-c', setup + f'{lib}/trc record {out} --topics '
                            '/trc/comfort_index'], cwd=tmp_path, env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        time.sleep(1.0)
        play = subprocess.run(['bash', '-c', setup + f'{lib}/trc play {bag} '
                               '--wait-for-subscribers --delay-s 0.5'], cwd=tmp_path,
                              env=env, capture_output=True, text=True, timeout=60)
        assert play.returncode == 0, play.stderr
        time.sleep(0.5)
        mon.send_signal(signal.SIGINT)
        mon_out = mon.communicate(timeout=20)[0].decode()
        time.sleep(1.0)
        rec.send_signal(signal.SIGINT)
        rec_out = rec.communicate(timeout=20)[0].decode()
    finally:
        for p in (mon, rec):
            if p.poll() is None:
                p.kill()
                p.wait()
    assert mon.returncode == 0, mon_out
    assert rec.returncode == 0, rec_out
    replay = subprocess.run([str(VENV / 'bin' / 'trc'), 'replay', str(bag), '--params',
                             str(params), '--json'], capture_output=True, text=True, timeout=60)
    assert replay.returncode == 0, replay.stderr
    wins = json.loads(replay.stdout)['windows']
    with AnyReader([out], default_typestore=recording_typestore()) as r:
        live = [r.deserialize(raw, c.msgtype) for c, _, raw in r.messages()]
    # the node publishes the last window when it stops (the data end there); that one can be
    # lost in transit as the process exits, so it is not required here (test_bag_ros checks
    # the flush): every other window must be there, in order, equal to the replay's
    assert len(wins) == 4 and len(wins) - 1 <= len(live) <= len(wins)
    for m, w in zip(live, wins):
        assert m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == w['t_end_ns']
        if w['valid']:
            assert abs(m.wz_vertical - w['wz_vertical']) <= 1e-9


def test_trc_launch_from_the_install_starts_the_node_scripts(ws, tmp_path):
    env = underlay_env()
    env['ROS_DOMAIN_ID'] = str((int(os.environ['ROS_DOMAIN_ID']) + 67) % 232)
    lib = ws / 'install' / 'trc_monitor' / 'lib' / 'trc_monitor'
    proc = subprocess.Popen(['bash', '-c', f'source {ws}/install/setup.bash && exec '
                             f'{lib}/trc_launch --processes --launch comfort_monitor'],
                            cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        probe = ('import rclpy, time\nrclpy.init()\nn = rclpy.create_node("trc_probe")\n'
                 'end = time.monotonic() + 20\nwhile time.monotonic() < end:\n'
                 '    names = set(n.get_node_names())\n'
                 '    if "comfort_monitor" in names: break\n'
                 '    time.sleep(0.2)\nprint(sorted(names))\n')
        out = subprocess.run([sys.executable, '-c', probe], env=env, capture_output=True,
                             text=True, timeout=40).stdout
        assert "'comfort_monitor'" in out, out
    finally:
        proc.send_signal(signal.SIGINT)
        log = proc.communicate(timeout=20)[0]
    assert proc.returncode == 0, log
    assert 'Traceback' not in log


def test_colcon_test_runs_the_fast_subset_with_real_counts(ws):
    run(ws, 'colcon', 'test', timeout=300)
    result = run(ws, 'colcon', 'test-result', '--all')
    # one JUnit file per pytest run, plus ctest's own Test.xml with one entry per run
    m = re.search(r'Summary: (\d+) tests, (\d+) errors, (\d+) failures, (\d+) skipped', result)
    assert m, result
    collected = subprocess.run([sys.executable, '-m', 'pytest', '--collect-only', '-q',
                                *[f'test/{t}.py' for t in FAST_TESTS]], cwd=ROOT,
                               capture_output=True, text=True).stdout
    expected = int(re.search(r'(\d+) tests? collected', collected).group(1))
    assert m.groups() == (str(expected + len(FAST_TESTS)), '0', '0', '0') and expected > 20
    xml = {p.stem for p in (ws / 'build' / 'trc_monitor' / 'test_results').rglob('*.xml')}
    assert xml == {f'{t}.xunit' for t in FAST_TESTS}


def test_symlink_install_links_the_python_package_to_the_sources(ws):
    # a build folder of its own: an existing copy-mode build/ cannot be switched to symlinks
    # (ament_cmake_python: "failed to create symbolic link ... Is a directory"), as for any
    # ament_cmake_python package; a user switching modes removes build/ and install/ first
    run(ws, 'colcon', 'build', '--symlink-install', '--build-base', 'build_sym',
        '--install-base', 'install_sym', timeout=600)
    site = ws / 'install_sym' / 'trc_monitor' / 'lib' / f'python{sys.version_info.major}.' \
        f'{sys.version_info.minor}' / 'site-packages'
    init = site / 'trc_monitor' / '__init__.py'
    assert init.is_symlink() or (site / 'trc_monitor').is_symlink()
    assert init.resolve() == (ws / 'src' / 'trc_monitor' / 'trc_monitor' / '__init__.py')
    out = sourced(ws, 'cd / && python3 -c "import trc_monitor_msgs.msg, trc_monitor.cli; '
                      'print(trc_monitor.cli.__file__)"', install='install_sym')
    assert out.strip().startswith(str(site))
