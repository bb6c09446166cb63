"""The project as a user and CI meet it: README commands, packaging, linters, the ROS boundary."""
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from trc_monitor.base.errors import CatalogError
from trc_monitor.base.resources import comfort_defaults, config_dirs, config_path

ROOT = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent


def readme_commands():
    text = (ROOT / 'README.md').read_text()
    return re.findall(r'```sh\n(.+?)\n```', text)


def test_readme_opens_with_the_two_commands_and_ci_runs_the_test_one():
    main_job, tests = readme_commands()[:2]
    assert main_job.startswith('./tools/bootstrap.sh && ') and ' replay bags/' in main_job
    assert tests == './tools/bootstrap.sh && .venv/bin/python -m pytest'
    ci = (ROOT / '.ci' / 'run').read_text().splitlines()
    assert tests in ci
    assert 'export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST' in ci


def test_readme_main_job_runs(tmp_path):
    cmd = readme_commands()[0].split(' && ')[1].split()
    proc = subprocess.run([str(ROOT / cmd[0]), *cmd[1:]], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert 'W_z meas' in proc.stdout and 'S10' in proc.stdout and 'alerts:' in proc.stdout


def test_package_xml_is_format_3_with_the_runtime_dependencies():
    root = ET.parse(ROOT / 'package.xml').getroot()
    assert root.get('format') == '3' and root.findtext('name') == 'trc_monitor'
    deps = {e.text for e in root.iter('exec_depend')}
    assert {'rclpy', 'sensor_msgs', 'nav_msgs', 'diagnostic_msgs', 'python3-numpy',
            'python3-scipy'} <= deps
    assert root.find('export/build_type').text == 'ament_cmake'      # CMakeLists.txt
    assert (ROOT / 'resource' / 'trc_monitor').is_file()             # the pip install's marker


def test_core_imports_without_rclpy():
    code = ('import sys, pkgutil, importlib, trc_monitor\n'
            'for m in pkgutil.walk_packages(trc_monitor.__path__, "trc_monitor."):\n'
            '    if not m.name.startswith(("trc_monitor.ros", "trc_monitor.cli.__main__")):\n'
            '        importlib.import_module(m.name)\n'
            'assert "rclpy" not in sys.modules, "the core imported rclpy"\n')
    subprocess.run([sys.executable, '-c', code], check=True, cwd=ROOT)


def test_rclpy_is_importable_from_the_venv():
    proc = subprocess.run([sys.executable, '-c', 'import rclpy, sensor_msgs.msg, nav_msgs.msg'],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_config_found_from_checkout_and_from_an_install_prefix(tmp_path, monkeypatch):
    assert config_path('comfort.yaml') == ROOT / 'config' / 'comfort.yaml'
    assert comfort_defaults() == {'window_s': 5.0, 'hop_s': 1.0, 'max_gap_s': 0.05,
                                  'restart_gap_s': 10.0, 'reorder_s': 0.05}
    share = tmp_path / 'share' / 'trc_monitor' / 'config'
    share.mkdir(parents=True)
    shutil.copy(ROOT / 'config' / 'comfort.yaml', share)
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path))
    assert share in config_dirs()


def _setup_data_files(monkeypatch):
    """The data_files setup.py declares: it runs against a stand-in for setuptools that
    records the arguments of ``setup()``."""
    import runpy
    import types
    seen = {}
    stub = types.ModuleType('setuptools')
    stub.setup = lambda **kw: seen.update(kw)
    stub.find_packages = lambda **kw: []
    monkeypatch.setitem(sys.modules, 'setuptools', stub)
    monkeypatch.chdir(ROOT)
    runpy.run_path(str(ROOT / 'setup.py'))
    return seen['data_files']


def test_sample_bags_found_from_checkout_and_from_an_install_prefix(tmp_path, monkeypatch):
    """trc fleet-synth's sample bag: found in the checkout, and, as setup.py installs it, under
    a prefix when there is no checkout beside the package."""
    import trc_monitor.base.resources as res
    assert res.sample_bag('isfahan_line1_50kmh') == ROOT / 'bags' / 'isfahan_line1_50kmh'
    installed = {}
    for dest, files in _setup_data_files(monkeypatch):
        for f in files:
            installed[f] = dest
    shipped = [p for p in (ROOT / 'bags').rglob('*') if p.is_file()]
    assert len(shipped) == 9                      # README.md and 4 bags of 2 files
    for p in shipped:                             # every file, to share/trc_monitor/bags/...
        rel = p.relative_to(ROOT).as_posix()
        assert installed.get(rel) == f'share/trc_monitor/{Path(rel).parent.as_posix()}', rel
    for rel, dest in installed.items():           # install it into a prefix as pip would
        if rel.startswith('bags/'):
            (tmp_path / dest).mkdir(parents=True, exist_ok=True)
            shutil.copy(ROOT / rel, tmp_path / dest)
    monkeypatch.setattr(res, 'CHECKOUT', tmp_path / 'no-checkout')
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path))
    found = res.sample_bag('isfahan_line1_50kmh')
    assert found == tmp_path / 'share' / 'trc_monitor' / 'bags' / 'isfahan_line1_50kmh'
    with pytest.raises(CatalogError, match="sample bag 'nope' not found in: "):
        res.sample_bag('nope')
    cmake = (ROOT / 'CMakeLists.txt').read_text()
    assert re.search(r'install\(DIRECTORY config launch bags DESTINATION', cmake)


@pytest.mark.parametrize('text,match', [('window_s: [1]', "key 'window_s': [1] is not a number"),
                                        ('hop: 1', "unknown key 'hop'"),
                                        ('- 1', 'expected a mapping'),
                                        ('a: [', 'not valid YAML'),
                                        ('window_s: 5', "missing key 'hop_s'")])
def test_bad_comfort_config(tmp_path, text, match):
    p = tmp_path / 'comfort.yaml'
    p.write_text(text)
    with pytest.raises(CatalogError, match=re.escape(match)):
        comfort_defaults(p)


def test_ruff():
    proc = subprocess.run([str(VENV_BIN / 'ruff'), 'check', '.'], cwd=ROOT, capture_output=True,
                          text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_mypy_on_the_core():
    env = dict(os.environ, MYPY_CACHE_DIR=str(ROOT / '.mypy_cache'))
    proc = subprocess.run([str(VENV_BIN / 'mypy')], cwd=ROOT, capture_output=True, text=True,
                          env=env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
